"""Argument checks shared by the environments (one message each)."""

from __future__ import annotations

import os
from typing import Any

from sim_core.validate import ParameterError


def render_mode_arg(modes, render_mode: str | None) -> str | None:
    """``render_mode``: None or one of ``modes`` (the env's ``metadata["render_modes"]``)."""
    if render_mode is not None and render_mode not in modes:
        raise ParameterError(f"render_mode must be None or one of {list(modes)}, got {render_mode!r}")
    return render_mode


def cache_arg(cache: Any):
    """``cache``: "default", a directory or None (the simulator's disk cache of track models)."""
    if not (cache is None or isinstance(cache, (str, os.PathLike))):
        raise ParameterError(f"cache must be 'default', a directory or None, got {cache!r}")
    return cache
