"""``python -m app kernels build|list|clear``: the compiled kernels the studio, the REST API and
the jobs use, built ahead of time into the persistent kernel cache (:mod:`core.kernel_cache`;
which kernels a robot needs: :mod:`core.kernel_catalog`)."""

from app.kernels.cli import main

__all__ = ["main"]
