"""The shipped models (README.md here), packaged as ``hsuav.models`` (pyproject.toml maps this
folder) so that a wheel install carries them: ``importlib.resources.files("hsuav.models")``."""
