"""The ``features`` config group (``conf/train/features/*.yaml``): how a recording becomes
model inputs -- its analysis windows, the TSA angle reference and the CNN image.

Training writes the resolved mapping into the model card (``ModelCard.features``) and
predict, evaluate and rig build their inputs from it again; the batch feature cache
(:mod:`gearml.datasets.feature_cache`) keys its entries by it. Every field has the default
of ``conf/train/features/default.yaml``, so a partial mapping (``{"window_s": 0.5}``) is
the defaults with that change::

    >>> FeatureConfig.from_dict({"window_s": 0.5, "image": {"n_freq": 32}}).image.n_freq
    32
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from gearml.common import config as _config

__all__ = ["FeatureConfig", "FeatureConfigError", "ImageConfig"]


class FeatureConfigError(ValueError):
    """A ``features`` setting that is no field or has the wrong type (names field and value)."""


@dataclass(frozen=True)
class ImageConfig:
    """The ``image`` mapping of ``conf/train/features/default.yaml``: the CNN's input image."""

    # stft: Kaiser STFT spectrogram in dB; tsa_residual: whitened TSA residual (angle x order,
    # dB re noise; needs the pinion's teeth and a tach or speed channel)
    kind: Literal["stft", "tsa_residual"] = "stft"
    n_freq: int = 64                 # image rows (frequency or order bins)
    n_time: int = 64                 # image columns (time frames or angle bins)
    f_min_hz: float = 0.0            # lowest STFT frequency kept
    f_max_hz: float | None = None    # highest STFT frequency kept (None: Nyquist)
    window_len: int = 256            # STFT window, samples
    beta: float = 5.0                # Kaiser window shape
    dynamic_range_db: float = 80.0   # dB below the image's peak that are kept


@dataclass(frozen=True)
class FeatureConfig:
    """The ``features`` config group (``conf/train/features/default.yaml``)."""

    window_s: float | None = None    # analysis window length (None: the whole recording)
    hop_s: float | None = None       # hop between windows (None: the window, no overlap)
    # TSA angle reference: tach = once-per-revolution tach marks; speed = the speed channel
    # integrated with 64 marks a revolution (an encoder-grade speed channel)
    tsa_angle: Literal["tach", "speed"] = "tach"
    image: ImageConfig = field(default_factory=ImageConfig)
    # true: add the baseline-relative statistics of each recording against its own unit's
    # healthy baseline (gearml.features.baseline; units designs, boosting); the model then
    # serves the baseline-relative task (ModelCard.monitoring)
    baseline: bool = False
    # true (units designs): add the learned matched-subspace statistics of the tooth's mesh
    # modulation (gearml.features.modulation), the subspace fitted on the training units'
    # pitted recordings and carried in the model card; with baseline the rel_ statistics and
    # the cold tsa_ ones, without (a cold model) the tsa_ ones, fitted on own residuals
    modulation: bool = False

    @classmethod
    def from_dict(cls, data, owner: str = "features") -> FeatureConfig:
        """The config of a ``features`` mapping (missing keys take their defaults), or
        :class:`FeatureConfigError` naming ``owner.field``, the value and the closest key."""
        return _config.from_dict(cls, data, owner=owner, error_cls=FeatureConfigError)

    def to_dict(self) -> dict:
        """The full ``features`` mapping, as written into model cards and cache folders."""
        return _config.to_dict(self)
