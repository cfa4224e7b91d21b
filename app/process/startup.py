"""The first half second of ``python -m app serve``: start-up work kept off the way to serving.

Three things a fresh server process did before it could answer a request, and did not need to:

* Garbage collections while importing: importing FastAPI, pydantic, numpy and the app creates
  hundreds of thousands of objects and hardly any garbage, and every full collection walked
  them all again (about 50 ms of CPU before the first request).
* Building the validators of every pydantic model defined at import (FastAPI's forty models of
  the OpenAPI document, the app's request, response and job models: about 130 ms of CPU). A
  process uses few of them soon (the OpenAPI models only for ``/openapi.json``, the job
  kinds' results only when documented), so they are defined with pydantic's ``defer_build``
  and each builds its validator on first use (a few milliseconds, once).
* Importing ``pydantic.v1`` (about 30 ms). FastAPI no longer accepts pydantic v1 models and
  imports the v1 package only to refuse one: it asks of every route's types, and of every
  object it encodes, whether it is a v1 model. This process has none, so the package is
  marked absent for good (``sys.modules``); FastAPI reads that import error as "no".

:func:`begin` (at exec) stops all three; :func:`end` (once the app is built) freezes what start-up
made, so no collection walks it again (as the studio does with what it builds later), turns
collections back on for the objects of requests, and lets models defined from then on build at
once. Only the server process does this: compute and job workers import as usual.
:data:`WORKERS_AFTER_LIMIT` bounds how long the server keeps its worker processes from
spawning while the studio builds.
"""

from __future__ import annotations

import gc
import sys

from pydantic import BaseModel

WORKERS_AFTER_LIMIT = 10.0
"""Seconds after the start that worker processes deferred until the studio is up spawn at the
latest (the job runner's and the API's compute pool's)."""

_begun = False
_gc_was_enabled = False


def begin() -> None:
    """Stop garbage collections, defer the validators of models defined from now on, and
    keep ``pydantic.v1`` out of this process."""
    global _begun, _gc_was_enabled
    if _begun:
        return
    _begun = True
    _gc_was_enabled = gc.isenabled()
    gc.disable()
    BaseModel.model_config["defer_build"] = True  # every model inherits its bases' config
    sys.modules.setdefault("pydantic.v1", None)  # type: ignore[arg-type]  # None: "not there"


def end() -> None:
    """Freeze start-up's objects, collect again, build new models at once; nothing unless
    :func:`begin` ran (a test calling the server in its own process, say)."""
    global _begun
    if not _begun:
        return
    _begun = False
    BaseModel.model_config.pop("defer_build", None)
    gc.freeze()
    if _gc_was_enabled:
        gc.enable()
