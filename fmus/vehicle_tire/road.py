"""Road profile under the footprint: a measured or generated ``x,z`` table,
linearly interpolated (MODEL.md section 5). Reading and checking live here, once,
for the vehicle FMU and for the master.
"""

from __future__ import annotations

import bisect
import math
import warnings
from pathlib import Path

import numpy as np

from ..common.errors import ModelError


class RoadProfile:
    """Piecewise-linear road height ``r(x)`` (up positive) and its slope ``r'(x)``."""

    def __init__(self, x, z, name: str = "road profile"):
        x = np.asarray(x, dtype=float)
        z = np.asarray(z, dtype=float)
        if x.ndim != 1 or z.shape != x.shape:
            raise ModelError(f"{name}: x and z must be two columns of equal length")
        if x.size < 2:
            raise ModelError(f"{name}: needs at least two points, has {x.size}")
        bad = ~(np.isfinite(x) & np.isfinite(z))
        if bad.any():
            i = int(np.argmax(bad))
            raise ModelError(f"{name}: non-finite value in row {i + 1} (x={x[i]!r}, z={z[i]!r})")
        dx = np.diff(x)
        if np.any(dx <= 0):
            i = int(np.argmax(dx <= 0))
            raise ModelError(f"{name}: x is not increasing at row {i + 2} (x={x[i + 1]!r})")
        self.name = name
        self.x = x
        self.z = z
        self.slopes = np.diff(z) / dx
        step = (x[-1] - x[0]) / (x.size - 1)
        # A uniform grid (every generated profile) is indexed directly, not searched.
        self._uniform = bool(np.allclose(dx, step, rtol=1e-9, atol=0.0))
        self._x0 = float(x[0])
        self._inv_dx = 1.0 / step
        self._lists: tuple[list, list, list] | None = None  # for sample_point

    @property
    def start(self) -> float:
        return float(self.x[0])

    @property
    def end(self) -> float:
        return float(self.x[-1])

    def require_covers(self, x_min: float, x_max: float) -> None:
        """Raise if the footprint's path ``[x_min, x_max]`` leaves the profile."""
        if x_min < self.start - 1e-12 or x_max > self.end + 1e-12:
            raise ModelError(
                f"{self.name}: covers x = [{self.start:g}, {self.end:g}] m but the "
                f"footprint travels over [{x_min:g}, {x_max:g}] m"
            )

    def _segment(self, xs: np.ndarray, ahead: int = 1) -> np.ndarray:
        # A point on a grid node takes the segment ahead in the direction of travel
        # (docs/MODEL.md; ahead = -1: right to left): the nudge of 1e-9 cells keeps a
        # node rounded to the other side from falling behind.
        if self._uniform:
            u = (xs - self._x0) * self._inv_dx
            if ahead > 0:
                j = (u + 1e-9).astype(np.intp)
            else:
                j = np.ceil(u - 1e-9).astype(np.intp) - 1
        else:
            j = np.searchsorted(self.x, xs, side="right" if ahead > 0 else "left") - 1
        # In place: np.clip's Python-level wrapper costs more than the sampling itself.
        np.maximum(j, 0, out=j)
        return np.minimum(j, self.x.size - 2, out=j)

    def sample(self, xs: np.ndarray, ahead: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Heights and slopes at ``xs`` (inside the profile); ``ahead``: the direction of
        travel (+1 or -1), whose segment a point on a grid node takes."""
        j = self._segment(xs, ahead)
        s = self.slopes[j]
        return self.z[j] + s * (xs - self.x[j]), s

    def sample_point(self, x: float, velocity: float) -> tuple[float, float]:
        """:meth:`sample_along` of the single point ``x`` (``xi = 0``), as floats: on one
        point numpy's per-call cost is all there is, so this is scalar arithmetic on the
        same formulas (the same bits)."""
        if self._lists is None:
            self._lists = (self.x.tolist(), self.z.tolist(), self.slopes.tolist())
        xl, zl, sl = self._lists
        if self._uniform:
            u0 = (x - self._x0) * self._inv_dx
            j = int(u0 + 1e-9) if velocity > 0 else math.ceil(u0 - 1e-9) - 1
        elif velocity > 0:
            j = bisect.bisect_right(xl, x) - 1
        else:
            j = bisect.bisect_left(xl, x) - 1
        j = min(max(j, 0), len(xl) - 2)
        s = sl[j]
        return (x - xl[j]) * s + zl[j], s * velocity

    def cells(self, xi: np.ndarray) -> np.ndarray | None:
        """Increasing offsets ``xi`` in grid cells, for :meth:`sample_along` (``None``:
        the grid is not uniform, and points are searched)."""
        return xi * self._inv_dx if self._uniform else None

    def sample_along(self, x: float, xi: np.ndarray, cells: np.ndarray | None, velocity: float,
                     out: np.ndarray) -> None:
        """Heights at ``x + xi`` and their rates ``velocity r'`` when ``x`` moves at
        ``velocity`` (the direction of travel, as :meth:`sample`'s ``ahead``), into the
        rows of ``out`` (2, n). ``xi`` increasing, ``cells`` its :meth:`cells`.

        Every step samples a footprint once: the offsets are scaled to cells once, the
        clamp to the profile is skipped when both ends are inside (the segments are
        monotone in ``xi``), and the arithmetic runs in place.
        """
        xs = x + xi
        if cells is None:
            j = self._segment(xs, 1 if velocity > 0 else -1)
        else:
            # As _segment(), with x's part of the cell coordinate added as one scalar: the
            # result moves by rounding only, far inside the nudge of 1e-9 cells.
            u0 = (x - self._x0) * self._inv_dx
            if velocity > 0:
                j = (cells + (u0 + 1e-9)).astype(np.intp)
            else:
                j = np.ceil(cells + (u0 - 1e-9)).astype(np.intp)
                j -= 1
            if j[0] < 0 or j[-1] > self.x.size - 2:
                np.maximum(j, 0, out=j)
                np.minimum(j, self.x.size - 2, out=j)
        s = self.slopes[j]
        r = out[0]
        np.subtract(xs, self.x[j], out=r)
        r *= s
        r += self.z[j]
        np.multiply(s, velocity, out=out[1])


    def require_under(self, x: float, reach: float, t: float, what: str = "footprint") -> None:
        """Raise if the footprint of half-length ``reach`` at ``x`` (time ``t``) leaves the
        profile: past the stop time checked at initialization the road may end."""
        slack = 1e-9 * max(1.0, abs(x))  # rounding of t, not a shorter road
        if x + reach > self.end + slack or x - reach < self.start - slack:
            raise ModelError(
                f"{self.name}: covers x = [{self.start:g}, {self.end:g}] m but the {what} "
                f"reaches [{x - reach:g}, {x + reach:g}] m at t = {t:.9g} s")

    def as_resources(self) -> dict:
        """The profile as data kept with an FMU state (:func:`road_of`)."""
        return {"road_x": self.x, "road_z": self.z, "road_name": self.name}


def road_of(resources: dict | None, road_file: str) -> RoadProfile | None:
    """An FMU's road: the profile kept with a restored state, else ``road_file``'s (None:
    a flat road)."""
    if resources and "road_x" in resources:
        return RoadProfile(resources["road_x"], resources["road_z"], resources["road_name"])
    return read_road_csv(road_file) if road_file else None


def read_road_csv(path: str | Path) -> RoadProfile:
    """Read a CSV road file with header ``x,z`` (metres)."""
    path = Path(path)
    name = f"road file {str(path)!r}"
    try:
        with open(path, encoding="utf-8") as fh, warnings.catch_warnings():
            # numpy warns of an empty table; "no data rows" below says it in one line.
            warnings.simplefilter("ignore")
            header = fh.readline().strip().lstrip("\ufeff")
            cols = [c.strip() for c in header.split(",")]
            if cols[:2] != ["x", "z"]:
                raise ModelError(f"{name}: header must be 'x,z', found {header!r}")
            data = np.loadtxt(fh, delimiter=",", usecols=(0, 1), ndmin=2)
    except OSError as exc:
        raise ModelError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ModelError(f"{name}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at "
                         f"position {exc.start}); save it as UTF-8 CSV") from None
    except ValueError as exc:
        raise ModelError(f"{name}: malformed ({exc})") from None
    if data.size == 0:
        raise ModelError(f"{name}: has no data rows")
    return RoadProfile(data[:, 0], data[:, 1], name=name)


def write_road_csv(path: str | Path, x: np.ndarray, z: np.ndarray) -> None:
    """Write ``x,z`` with full double precision (read back bit for bit)."""
    data = np.column_stack([np.asarray(x, float), np.asarray(z, float)])
    np.savetxt(path, data, delimiter=",", header="x,z", comments="", fmt="%.17g")
