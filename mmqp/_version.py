"""The version of mmqp, written in this one place.

The build reads it (``[tool.setuptools.dynamic]`` in ``pyproject.toml``), so it
is the installed distribution's version too, which every Run records
(:func:`mmqp.files.provenance.package_versions`); ``mmqp --version`` shows it.
"""

__all__ = ["__version__"]

__version__ = "0.2.0"
