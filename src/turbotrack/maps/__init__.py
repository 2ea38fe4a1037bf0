"""Component maps: data, interpolation and design-point scaling.

Packaged maps (``turbotrack/maps/data``, NASA NPSS public maps as distributed in om-pycycle 4.4.0,
Apache-2.0, see ``data/NOTICE``): ``axi5`` (fan), ``hpcmap`` (HPC), ``ncp01`` (alternative
compressor), ``hpt1269`` (HPT), ``lpt2269`` (LPT). Load one with :func:`load_map`; pass
``m = map.arrays()`` to the numba kernels :func:`compressor_read`, :func:`turbine_read`,
:func:`surge_pressure_ratio_and_flow` (and the scaled variants) from compiled code.

Scaling (computed once at the design point by :func:`compressor_scalars` /
:func:`turbine_scalars`, then applied unchanged off design)::

    compressor:  NcMap = s_nc*Nc            Wc = s_wc*WcMap
                 PR = s_pr*(PRmap - 1) + 1  eff = s_eff*effMap
    turbine:     NpMap = s_np*Np  [%]       PRmap = 1 + s_pr*(PR - 1)
                 Wp = s_wp*WpMap            eff = s_eff*effMap

Off-map POLICY
--------------
1. During Newton iterations maps are never clipped: outside its table a map continues as the
   straight line through the edge value with the edge slope (C1 across the edge; see
   :mod:`turbotrack.maps.interp`). The solver may therefore cross an edge and come back without
   seeing a kink or a flat, zero-derivative region. The kernels return an off-map ``code``
   (0 inside; bits 1/2: x axis below/above, 4/8: y axis below/above; x = corrected speed,
   y = R-line for compressors, pressure ratio for turbines) that the solver may ignore while it
   iterates.
2. At a converged operating point, any map read outside its table is reported by the engine
   solver in its diagnostics (component, axis, value, table range; text from
   :func:`describe_offmap`) and raises an :class:`~turbotrack.errors.OffMapWarning`. The result
   is an extrapolation and should be treated as less reliable.
3. A compressor R-line below ``rline_stall`` (1.0 on the packaged maps: the surge line) at a
   converged point means the compressor operates beyond its surge line; the engine solver
   reports this as a :class:`~turbotrack.errors.SurgeError`. Surge margin is computed from
   :func:`surge_pressure_ratio_and_flow` (map values on the stall line at the same speed).

The reporting in 2 and 3 is done by the engine solver; this package supplies the codes, the
texts and the surge-line reads.
"""

from .interp import (
    OFFMAP_X_HIGH,
    OFFMAP_X_LOW,
    OFFMAP_Y_HIGH,
    OFFMAP_Y_LOW,
    compressor_read,
    compressor_read_scaled,
    interp2,
    offmap_code,
    surge_pressure_ratio_and_flow,
    turbine_read,
    turbine_read_scaled,
)
from .loader import (
    PACKAGED_MAPS,
    CompressorMap,
    CompressorPoint,
    CompressorScalars,
    TurbineMap,
    TurbinePoint,
    TurbineScalars,
    compressor_scalars,
    describe_offmap,
    load_map,
    turbine_scalars,
)

__all__ = [
    "OFFMAP_X_LOW",
    "OFFMAP_X_HIGH",
    "OFFMAP_Y_LOW",
    "OFFMAP_Y_HIGH",
    "interp2",
    "offmap_code",
    "compressor_read",
    "turbine_read",
    "surge_pressure_ratio_and_flow",
    "compressor_read_scaled",
    "turbine_read_scaled",
    "PACKAGED_MAPS",
    "CompressorMap",
    "TurbineMap",
    "CompressorPoint",
    "TurbinePoint",
    "CompressorScalars",
    "TurbineScalars",
    "load_map",
    "compressor_scalars",
    "turbine_scalars",
    "describe_offmap",
]
