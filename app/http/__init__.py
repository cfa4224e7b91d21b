"""The REST API (FastAPI): the only package that imports FastAPI."""

from app.http.api import API_PREFIX, create_api

__all__ = ["API_PREFIX", "create_api"]
