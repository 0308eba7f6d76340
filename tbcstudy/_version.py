"""The package version, declared once: pyproject.toml (``[tool.setuptools.dynamic]``) and ``tbcstudy.__version__``
read it, and the layers that record it (run attributes, store provenance, run keys) import it from here, not the
package root (a leaf: importing it loads nothing else)."""

__version__ = "0.4.3"
