"""fricctl's version and the version of its HDF5 result layout (a leaf module: imports nothing)."""

__version__ = "0.1.0"

#: Version of the HDF5 result layout; readers refuse files with another major version.
LAYOUT_VERSION = "1.0"

__all__ = ["__version__", "LAYOUT_VERSION"]
