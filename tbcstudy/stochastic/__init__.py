"""The stochastic layer (seed Sec. 2.8): input distributions, point estimates, Monte-Carlo sampling,
moments, densities from moments, reliability and fragility.

Solver-independent: works on numpy arrays and on xarray objects along a run dimension (dask stays lazy);
reads the attenuation table through the data leaf ``tbcstudy.params``, imports no part of the core's solver,
and never matplotlib. xarray is
imported only when xarray objects are passed in.
"""

from .density import (
    RECOMMENDATIONS,
    DensityQuality,
    MaxEntDensity,
    PolynomialDensity,
    hankel_condition,
    maxent_pdf,
    polynomial_pdf,
    quality,
    recommend,
    recommendation_reason,
)
from .distributions import (
    ATTENUATION_AXES,
    ATTENUATION_REGIONS,
    GAL_PER_G,
    TruncatedGutenbergRichter,
    as_distribution,
    attenuation_coefficients,
    attenuation_pga,
)
from .fragility import (
    FRAGILITY_STATUS,
    Fragility,
    FragilityAssessment,
    FragilityBound,
    StripeFragility,
    assess_fragility,
    fit_fragility,
    fit_stripes,
    fragility_bound,
    group_by_intensity,
)
from .moments import MomentSet, blocked_moments, central_from_raw, moments, raw_from_central
from .nataf import nataf_correlation, normal_to, to_normal, to_physical, to_standard
from .pem import (
    Design,
    OutsideSupportError,
    check_support,
    gauss_hermite_standard,
    gauss_rule,
    point_design,
    point_estimates,
)
from .reliability import (
    Exceedance,
    clopper_pearson_interval,
    exceedance,
    first_passage,
    reliability_curve,
    wilson_interval,
)
from .sampling import mc_estimate, run_seed_ints, run_seeds, running_estimates, sample, uniform_sample
from .variance import VarianceShares, variance_shares

__all__ = [
    "TruncatedGutenbergRichter", "attenuation_pga", "attenuation_coefficients", "as_distribution",
    "ATTENUATION_REGIONS", "ATTENUATION_AXES", "GAL_PER_G",
    "normal_to", "to_normal", "to_physical", "to_standard", "nataf_correlation",
    "point_estimates", "point_design", "gauss_rule", "gauss_hermite_standard", "check_support", "Design",
    "OutsideSupportError",
    "moments", "blocked_moments", "MomentSet", "raw_from_central", "central_from_raw",
    "polynomial_pdf", "maxent_pdf", "PolynomialDensity", "MaxEntDensity", "hankel_condition", "quality", "recommend",
    "recommendation_reason", "RECOMMENDATIONS",
    "DensityQuality",
    "exceedance", "reliability_curve", "first_passage", "Exceedance", "wilson_interval",
    "clopper_pearson_interval",
    "sample", "uniform_sample", "run_seeds", "run_seed_ints", "mc_estimate", "running_estimates",
    "fit_fragility", "Fragility", "group_by_intensity", "assess_fragility", "FragilityAssessment", "FragilityBound",
    "fragility_bound", "FRAGILITY_STATUS", "fit_stripes", "StripeFragility",
    "variance_shares", "VarianceShares",
]
