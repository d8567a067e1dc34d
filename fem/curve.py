"""The mesh stiffness curve k_m(x): the common result of every stiffness method, its
positions, and its CSV form.

Positions are the pinion-centre position ``X`` (m) along the rack segment (see
:mod:`rackdyn.meshes.geometry`). Two spans are used:

* ``"bay"``: one support bay, ``X`` from support ``j`` to support ``j + 1`` (end excluded), the
  period of the support-modulated curve when the rack is long compared with a bay. The default
  bay is the one left of the middle support, away from the segment ends.
* ``"segment"``: the whole rack segment, ``X`` from 0 to its length (end excluded). Contacts that
  fall beyond the segment load the neighbouring (identical) segment.

CSV columns carry their units: ``position_m``, ``pairs_in_contact``, ``pair_<i>_stiffness_N_per_m``
(stiffness of pair ``i`` alone, including its share of the rack-body compliance; 0 when not in
contact), ``pair_<i>_load_share`` (-), ``mesh_stiffness_N_per_m``. Pair 1 is the pair nearest
to leaving the path of contact. A staggered rack's whole-pinion curve lists the pairs lamella
by lamella and adds ``lamella_<j>_stiffness_N_per_m`` and ``lamella_<j>_load_share``.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from rackdyn.meshes.files import atomic_write_text
from rackdyn.meshes.geometry import PinionRackGeometry

if TYPE_CHECKING:  # pandas is imported where a table is read or made
    import pandas as pd

__all__ = ["CurveFileError", "StiffnessCurve", "curve_positions", "default_bay", "positions_for",
           "read_curve_csv"]


class CurveFileError(ValueError):
    """A stiffness curve file that cannot be read; the message names the file, the column or
    rule it breaks and what is allowed. (A file, not a case: not a CaseError.)"""


def default_bay(geo: PinionRackGeometry) -> int:
    """Index of the default support bay: the one left of the middle support."""
    n_bays = len(geo.support_positions) - 1
    return max((n_bays - 1) // 2, 0)


def curve_positions(geo: PinionRackGeometry, span: str = "bay", positions_per_pitch: int = 50,
                    bay: int | None = None, n_positions: int | None = None) -> np.ndarray:
    """Pinion positions (m) for a stiffness curve over a support bay or the whole segment.

    ``n_positions`` overrides ``positions_per_pitch``. Uniform, end point excluded, so the
    samples cover exactly one period of a periodic curve.
    """
    if span == "bay":
        sup = geo.support_positions
        if len(sup) < 2:
            raise ValueError("a support bay needs at least two supports")
        j = default_bay(geo) if bay is None else bay
        if not 0 <= j < len(sup) - 1:
            raise ValueError(f"bay = {bay!r}: must be between 0 and {len(sup) - 2}")
        start, length = sup[j], sup[j + 1] - sup[j]
    elif span == "segment":
        start, length = 0.0, geo.rack_length
    else:
        raise ValueError(f"span = {span!r}: must be 'bay' or 'segment'")
    if n_positions is None:
        if positions_per_pitch < 2:
            raise ValueError(f"positions_per_pitch = {positions_per_pitch!r}: must be >= 2")
        n_positions = int(round(positions_per_pitch * length / geo.pitch))
    if n_positions < 2:
        raise ValueError(f"n_positions = {n_positions!r}: must be >= 2")
    return start + length * np.arange(n_positions) / n_positions


def positions_for(geo: PinionRackGeometry, positions_per_pitch: int, span: str = "bay",
                  positions=None, n_positions: int | None = None, bay: int | None = None
                  ) -> np.ndarray:
    """Explicit ``positions`` (m) as an array, else :func:`curve_positions` of the span."""
    if positions is not None:
        return np.asarray(positions, dtype=float)
    return curve_positions(geo, span, positions_per_pitch, bay, n_positions)


@dataclass(frozen=True)
class StiffnessCurve:
    """A mesh stiffness curve k_m(x).

    Attributes
    ----------
    method : "analytical", "fe", "iso" or a file name
    position : (n,) m -- pinion centre position along the rack
    mesh_stiffness : (n,) N/m
    pair_stiffness : (n, k) N/m -- each pair alone (0 when not in contact)
    load_share : (n, k) -- F_i / F of each pair
    pairs_in_contact : (n,) int
    pitch, support_spacing : m
    metadata : free-form description (what the curve was computed from)
    lamella_stiffness : (n, J) N/m or None -- a staggered rack's whole-pinion curve: each
        lamella-disc pair's mesh stiffness (with its shaft coupling, rackdyn.fem.lamellae);
        its pairs are then listed lamella by lamella
    lamella_share : (n, J) or None -- each disc's share of the load
    """

    method: str
    position: np.ndarray
    mesh_stiffness: np.ndarray
    pair_stiffness: np.ndarray
    load_share: np.ndarray
    pairs_in_contact: np.ndarray
    pitch: float
    support_spacing: float
    metadata: dict = field(default_factory=dict)
    lamella_stiffness: np.ndarray | None = None
    lamella_share: np.ndarray | None = None

    @property
    def mean(self) -> float:
        """Mean mesh stiffness (N/m) over the curve's samples."""
        return float(np.mean(self.mesh_stiffness))

    @property
    def peak_to_peak(self) -> float:
        """max - min of the mesh stiffness (N/m)."""
        return float(np.ptp(self.mesh_stiffness))

    def to_dataframe(self) -> pd.DataFrame:
        """The curve as a table with units in the column names."""
        import pandas as pd

        cols = {"position_m": self.position, "pairs_in_contact": self.pairs_in_contact}
        for i in range(self.pair_stiffness.shape[1]):
            cols[f"pair_{i + 1}_stiffness_N_per_m"] = self.pair_stiffness[:, i]
        for i in range(self.load_share.shape[1]):
            cols[f"pair_{i + 1}_load_share"] = self.load_share[:, i]
        if self.lamella_stiffness is not None:
            for j in range(self.lamella_stiffness.shape[1]):
                cols[f"lamella_{j}_stiffness_N_per_m"] = self.lamella_stiffness[:, j]
                cols[f"lamella_{j}_load_share"] = self.lamella_share[:, j]
        cols["mesh_stiffness_N_per_m"] = self.mesh_stiffness
        return pd.DataFrame(cols)

    def write_csv(self, path) -> None:
        """Write the curve as CSV (atomic: temporary file, then rename)."""
        buf = io.StringIO()
        self.to_dataframe().to_csv(buf, index=False, float_format="%.9g")
        atomic_write_text(path, buf.getvalue())


#: Plausible range of a mesh (or pair) stiffness in a curve file: up to 1e12 N/m = 1e6 N/um,
#: a thousand times the stiffest gear meshes (ISO 6336-1 c_gamma ~ 20 N/(mm um) x 1 m face).
MAX_STIFFNESS_N_PER_M = 1e12


def _column(df: pd.DataFrame, col: str, where: str, lo: float, hi: float, *,
            lo_open: bool = False, whole: bool = False) -> np.ndarray:
    """One column as floats, every cell a finite number in [lo, hi] (lo excluded if open)."""
    import pandas as pd

    values = pd.to_numeric(df[col], errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    bad |= (values <= lo) if lo_open else (values < lo)
    bad |= values > hi
    if whole:
        bad |= np.isfinite(values) & (values != np.round(values))
    if bad.any():
        i = int(np.argmax(bad))
        what = "a whole number" if whole else "a finite number"
        rng = f"{'>' if lo_open else '>='} {lo:g} and <= {hi:g}"
        cell = df[col].iloc[i]
        shown = repr(cell) if isinstance(cell, str) else f"{float(cell):g}"
        raise CurveFileError(f"{where}: column {col!r}, row {i + 1}: {shown} is not "
                             f"allowed; must be {what} {rng}")
    return values


def read_curve_csv(path, pitch: float = math.nan, support_spacing: float = math.nan
                   ) -> StiffnessCurve:
    """Read a stiffness curve CSV (as written by :meth:`StiffnessCurve.write_csv`).

    Only ``position_m`` and ``mesh_stiffness_N_per_m`` are required; positions must be
    uniformly spaced and increasing, stiffness finite, positive and at most
    :data:`MAX_STIFFNESS_N_PER_M`; the optional pair columns are checked likewise (pair
    stiffness >= 0, load share from 0 to 1, pairs in contact a whole number from 0 to 10).
    Every refusal is a :class:`CurveFileError` naming the file, the column and the row.
    """
    import pandas as pd

    path = Path(path)
    where = f"stiffness file {str(path)!r}"
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().rstrip("\r\n").split(",")
        df = pd.read_csv(path, encoding="utf-8")
    except FileNotFoundError:
        raise CurveFileError(f"{where} does not exist") from None
    except UnicodeDecodeError as exc:
        raise CurveFileError(f"{where} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at "
                             f"offset {exc.start})") from None
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise CurveFileError(f"{where} is not a readable CSV: {exc}") from None
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise CurveFileError(f"{where}: column {dup[0]!r} appears more than once")
    for col in ("position_m", "mesh_stiffness_N_per_m"):
        if col not in df.columns:
            found = ", ".join(map(str, df.columns))
            raise CurveFileError(f"{where} has no column {col!r}; found {found}")
    if len(df) < 4:
        raise CurveFileError(f"{where}: needs >= 4 rows, found {len(df)}")
    x = _column(df, "position_m", where, -1e6, 1e6)
    k = _column(df, "mesh_stiffness_N_per_m", where, 0.0, MAX_STIFFNESS_N_PER_M, lo_open=True)
    dx = np.diff(x)
    if np.any(dx <= 0) or np.ptp(dx) > 1e-6 * abs(dx.mean()) + 1e-12:
        raise CurveFileError(f"{where}: column 'position_m' must increase uniformly")
    pair_cols = sorted(c for c in df.columns if c.endswith("_stiffness_N_per_m")
                       and c.startswith("pair_"))
    share_cols = sorted(c for c in df.columns if c.endswith("_load_share")
                        and c.startswith("pair_"))
    pairs = (np.column_stack([_column(df, c, where, 0.0, MAX_STIFFNESS_N_PER_M)
                              for c in pair_cols]) if pair_cols else k[:, None])
    share = (np.column_stack([_column(df, c, where, 0.0, 1.0) for c in share_cols])
             if share_cols else np.ones((len(x), 1)))
    n = (_column(df, "pairs_in_contact", where, 0, 10, whole=True).astype(int)
         if "pairs_in_contact" in df.columns else np.ones(len(x), dtype=int))
    return StiffnessCurve(str(path), x, k, pairs, share, n, pitch, support_spacing,
                          {"source": str(path)})
