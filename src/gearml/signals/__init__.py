"""Signals: the sensor model that turns simulated motion into a recorded channel."""

from gearml.signals.sensor import (
    SensorModel,
    add_white_noise,
    antialias_fir,
    decimate_to_rate,
    decimation_factor,
    housing_mode_sos,
    housing_response_analog,
    housing_transfer,
    tach_edges,
    tach_pulses,
)

__all__ = [
    "SensorModel",
    "add_white_noise",
    "antialias_fir",
    "decimate_to_rate",
    "decimation_factor",
    "housing_mode_sos",
    "housing_response_analog",
    "housing_transfer",
    "tach_edges",
    "tach_pulses",
]
