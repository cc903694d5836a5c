"""Radio: Sionna RT scenes and radio maps, WAN's beam-sweep measurement, path estimation and link state."""

from piprl.radio.cache import build_radio_map, load_or_build
from piprl.radio.config import RadioConfig
from piprl.radio.features import FEATURE_NAMES, NUM_FEATURES, wireless_features
from piprl.radio.measurement import BeamSweep, ChannelPaths, MeasurementConfig, PathEstimate
from piprl.radio.radiomap import LinkState, RadioMap

__all__ = [
    "FEATURE_NAMES", "NUM_FEATURES", "BeamSweep", "ChannelPaths", "LinkState", "MeasurementConfig",
    "PathEstimate", "RadioConfig", "RadioMap", "build_radio_map", "load_or_build", "wireless_features",
]
