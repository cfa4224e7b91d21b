"""The viser studio: the only package that talks to viser."""

from app.studio.studio import Studio

__all__ = ["Studio"]
