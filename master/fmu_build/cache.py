"""The FMUs a co-simulation uses when none are given: built once into a cache and
rebuilt when the installed sources change (:func:`~.builder.stale_fmus`), each on
its own: a missing ``Bridge_K<K>.fmu`` is built without rebuilding the others."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from cbv_cosim.fmu_build.builder import build_fmus, damaged_fmus, fmu_specs, stale_fmus


def default_fmu_dir() -> Path:
    """``$CBV_FMU_DIR``, else ``cbv-cosim/fmus`` in the user's cache folder."""
    env = os.environ.get("CBV_FMU_DIR")
    if env:
        return Path(env)
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(cache) / "cbv-cosim" / "fmus"


def ensure_fmus(fmu_dir: Path | None, contacts: int = 1) -> Path:
    """The folder holding up-to-date FMUs: ``VehicleTire.fmu``, ``Bridge.fmu`` and,
    for ``contacts`` > 1, ``Bridge_K<contacts>.fmu``. Those missing or stale are
    built (the others stay), as is one whose content is not what the build wrote
    (a damaged cache: rebuilt, with a warning saying so)."""
    fmu_dir = default_fmu_dir() if fmu_dir is None else Path(fmu_dir)
    wanted = (contacts,)
    stale = stale_fmus(fmu_dir, wanted)
    if stale:
        build_fmus(fmu_dir, wanted, models=stale)
    fresh = {f"{name}.fmu" for name in stale}
    damaged = [name for name in damaged_fmus(fmu_dir, wanted) if name not in fresh]
    if damaged:
        warnings.warn(f"the cached {', '.join(damaged)} in {fmu_dir} changed since it was "
                      "built; rebuilding", stacklevel=2)
        by_file = {spec.file_name: spec.model_identifier for spec in fmu_specs(wanted)}
        build_fmus(fmu_dir, wanted, models=[by_file[name] for name in damaged])
    return fmu_dir


__all__ = ["default_fmu_dir", "ensure_fmus"]
