"""The compiled kernels the studio, the REST API and the jobs use, built ahead of time into the
persistent kernel cache (``python -m app kernels build|list|clear``)."""

from app.kernels.catalog import KernelEntry, default_kernels

__all__ = ["KernelEntry", "default_kernels"]
