"""PMSM flux-linkage and torque maps: the table and its interpolation (:mod:`.table`), files (:mod:`.io`),
generated maps (:mod:`.synthetic`) and the torque over one revolution (:mod:`.analysis`)."""

from workbench.maps.pmsm.analysis import (
    iq_for_torque,
    mean_torque,
    periods_per_revolution,
    torque_ripple,
    torque_spectrum,
)
from workbench.maps.pmsm.io import read_pmsm_maps, write_pmsm_maps
from workbench.maps.pmsm.synthetic import (
    SyntheticPmsmParams,
    linear_pmsm_maps,
    synthetic_coenergy,
    synthetic_pmsm_maps,
    synthetic_ripple_coefficients,
)
from workbench.maps.pmsm.table import CLAMP_NAMES, OUTPUT_NAMES, PARTIAL_NAMES, TABLE_NAMES, PmsmMaps, default_period

__all__ = [
    "PmsmMaps",
    "TABLE_NAMES",
    "PARTIAL_NAMES",
    "OUTPUT_NAMES",
    "CLAMP_NAMES",
    "default_period",
    "read_pmsm_maps",
    "write_pmsm_maps",
    "SyntheticPmsmParams",
    "linear_pmsm_maps",
    "synthetic_coenergy",
    "synthetic_pmsm_maps",
    "synthetic_ripple_coefficients",
    "iq_for_torque",
    "mean_torque",
    "periods_per_revolution",
    "torque_ripple",
    "torque_spectrum",
]
