"""splatwear: interactive mix-and-match try-on of multilayer Gaussian-splat garments.

Importing the package points the caches of its heavy dependencies (Warp kernels, the anny
body model) into ``$SPLATWEAR_CACHE`` before either is imported; see :mod:`splatwear.paths`.
"""

from splatwear import paths as _paths

_paths.configure_dependency_caches()

from splatwear.errors import SplatwearError  # noqa: E402

__version__ = "0.1.0"
__all__ = ["SplatwearError", "__version__"]
