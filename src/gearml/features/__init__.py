"""Features: STFT and spectrogram images, RPM-frequency / order maps, speed from a tach,
time-synchronous averaging with gear condition metrics, flat scalar feature dicts, and
baseline-relative statistics of a TSA against its unit's healthy baseline (``baseline``),
the learned matched-subspace detector of a tooth's mesh modulation (``modulation``) and
faulty-tooth localization (``localization``).

Plain functions on arrays (scipy.signal style), SI units in argument names; speeds in rpm,
orders in multiples of the reference shaft's rotation frequency.
"""

from gearml.features.baseline import BASELINE_KEYS, TSABaseline, baseline_statistics, tsa_baseline
from gearml.features.scalar import scalar_features
from gearml.features.spectral import (
    DEFAULT_KAISER_BETA,
    DEFAULT_WINDOW_LEN,
    AngularSignal,
    OrderTracks,
    RpmFrequencyMap,
    RpmOrderMap,
    angular_resample,
    kaiser_stft,
    order_spectrum,
    order_tracks,
    rpm_frequency_map,
    rpm_order_map,
    shaft_angle_from_rpm,
    spectrogram,
    spectrogram_image,
    stft,
)
from gearml.features.tach import TachRpm, rpm_from_tach, tach_edge_times
from gearml.features.tsa import (
    TSAResult,
    TSASignals,
    envelope_spectrum,
    fm4,
    gear_condition_metrics,
    m6a,
    m8a,
    na4,
    rev_times_from_rpm,
    time_synchronous_average,
    tsa_signals,
)

__all__ = [
    "BASELINE_KEYS",
    "TSABaseline",
    "baseline_statistics",
    "tsa_baseline",
    "DEFAULT_KAISER_BETA",
    "DEFAULT_WINDOW_LEN",
    "AngularSignal",
    "OrderTracks",
    "RpmFrequencyMap",
    "RpmOrderMap",
    "TSAResult",
    "TSASignals",
    "TachRpm",
    "angular_resample",
    "envelope_spectrum",
    "fm4",
    "gear_condition_metrics",
    "kaiser_stft",
    "m6a",
    "m8a",
    "na4",
    "order_spectrum",
    "order_tracks",
    "rev_times_from_rpm",
    "rpm_frequency_map",
    "rpm_from_tach",
    "rpm_order_map",
    "scalar_features",
    "shaft_angle_from_rpm",
    "spectrogram",
    "spectrogram_image",
    "stft",
    "tach_edge_times",
    "time_synchronous_average",
    "tsa_signals",
]
