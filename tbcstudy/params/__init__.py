"""Parameter library data files (TOML), loaded and validated by tbcstudy.core.params.

``table(stem)`` is the one raw reader of a shipped file (stdlib only, a leaf): the stochastic layer reads the
attenuation table (seed Table 5) through it, so that it needs no part of the core, and every value keeps its
``source`` and ``status`` beside it.
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources

__all__ = ["table"]


@cache
def table(stem: str) -> dict:
    """The parsed ``tbcstudy/params/<stem>.toml`` (entries as inline tables ``{value, source, status, ...}``)."""
    return tomllib.loads(resources.files(__name__).joinpath(f"{stem}.toml").read_text(encoding="utf-8"))
