"""The FMUs a co-simulation uses when none are given: built once into a cache and
rebuilt when the installed sources change (:func:`~.builder.fmus_are_stale`)."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from cbv_cosim.fmu_build.builder import build_fmus, damaged_fmus, fmus_are_stale


def default_fmu_dir() -> Path:
    """``$CBV_FMU_DIR``, else ``cbv-cosim/fmus`` in the user's cache folder."""
    env = os.environ.get("CBV_FMU_DIR")
    if env:
        return Path(env)
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(cache) / "cbv-cosim" / "fmus"


def ensure_fmus(fmu_dir: Path | None) -> Path:
    """The folder holding up-to-date FMUs, building them if missing or stale, or if
    one's content is not what the build wrote (a damaged cache: rebuilt, with a
    warning saying so)."""
    fmu_dir = default_fmu_dir() if fmu_dir is None else Path(fmu_dir)
    if fmus_are_stale(fmu_dir):
        build_fmus(fmu_dir)
        return fmu_dir
    damaged = damaged_fmus(fmu_dir)
    if damaged:
        warnings.warn(f"the cached {', '.join(damaged)} in {fmu_dir} changed since it was "
                      "built; rebuilding", stacklevel=2)
        build_fmus(fmu_dir)
    return fmu_dir


__all__ = ["default_fmu_dir", "ensure_fmus"]
