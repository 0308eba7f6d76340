"""The excitations of a scenario as xarray Datasets (INTERFACE.md "Inputs and modes").

``irregularity_dataset(scenario)``: ``vertical`` and ``lateral`` (x, rail), ``vertical_profile``, ``alignment``,
``cross_level``, ``gauge`` (x). ``ground_motion_dataset(scenario)``: ``acceleration``, ``velocity``,
``displacement`` (time, component). Names, dims and CF attributes come from :mod:`tbcstudy.data.schema`.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from tbcstudy.core.constants import COMPONENTS
from tbcstudy.core.excitation import ground_motion as _gm
from tbcstudy.core.excitation import irregularity as _irr
from tbcstudy.core.model.build import build_model
from tbcstudy.data import schema

RAILS = ("left", "right")

IRREGULARITY_CONVENTION = (
    "x forward, y left, z up. PSD one-sided in Omega (rad/m): variance = integral of S over the band. "
    "r(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k). Rails (seed eq. 29): "
    "z_L,R = r_v +/- b r_c, y_L,R = r_a +/- r_g/2; + z raises the rail top, + y moves the rail left, "
    "+ cross level = left rail higher, + gauge = wider.")


def _var(name: str, data) -> tuple:
    sp = schema.spec(name)
    return sp.dims, np.asarray(data), sp.attrs()


def _coord(name: str, values) -> tuple:
    units, long_name = schema.COORDS[name]
    return name, np.asarray(values, dtype=float), {"units": units, "long_name": long_name}


def profile_dataset(profile: _irr.IrregularityProfile) -> xr.Dataset:
    """An :class:`IrregularityProfile` as a Dataset."""
    table = profile.table
    rv, ra, rc, rg = profile.components
    ds = xr.Dataset(
        {"vertical": _var("vertical", table[:, 0:2]), "lateral": _var("lateral", table[:, 2:4]),
         "vertical_profile": _var("vertical_profile", rv), "alignment": _var("alignment", ra),
         "cross_level": _var("cross_level", rc), "gauge": _var("gauge", rg)},
        coords={"x": _coord("x", profile.x),
                "rail": ("rail", np.array(RAILS, dtype=object), {"long_name": "rail (left = +y side)"})},
        attrs={"irregularity": profile.name, "irregularity_seed": -1 if profile.seed is None else profile.seed,
               "irregularity_wavelength_m": list(profile.wavelength_m), "half_gauge_b_m": profile.b_m,
               "dx_m": profile.dx_m, "convention": IRREGULARITY_CONVENTION})
    return ds


def irregularity_dataset(scenario) -> xr.Dataset:
    """The scenario's rail irregularity over every position a wheel visits (x from minus the approach length
    to the first axle's last position plus a margin)."""
    return profile_dataset(build_model(scenario).irregularity.profile())


def motion_dataset(motion: _gm.GroundMotion) -> xr.Dataset:
    """A :class:`GroundMotion` as a Dataset."""
    attrs = {"earthquake_model": motion.model, "earthquake_start_s": motion.start_s,
             "record_duration_s": motion.record_duration_s,
             "convention": "components along x (longitudinal, forward), y (lateral, left), z (vertical, up); "
                           "zero before the earthquake start; velocity and displacement after baseline "
                           "correction; PSD one-sided in omega (rad/s)"}
    if motion.pga_m_per_s2 is not None:
        attrs["pga_target_m_per_s2"] = [float(v) for v in motion.pga_m_per_s2]
    if motion.scale is not None:
        attrs["pga_scale_factor"] = [float(v) for v in motion.scale]
    if motion.spectral_intensity_m2_per_s3 is not None:
        attrs["spectral_intensity_S0_m2_per_s3"] = [float(v) for v in motion.spectral_intensity_m2_per_s3]
    return xr.Dataset(
        {"acceleration": _var("acceleration", motion.acceleration),
         "velocity": _var("velocity", motion.velocity),
         "displacement": _var("displacement", motion.displacement)},
        coords={"time": _coord("time", motion.t_s),
                "component": ("component", np.array(COMPONENTS, dtype=object),
                              {"long_name": "ground motion component"})},
        attrs=attrs)


def ground_motion_dataset(scenario) -> xr.Dataset:
    """The scenario's ground motion on its time axis (t = 0 at the start of the simulation)."""
    return motion_dataset(build_model(scenario).ground_motion())
