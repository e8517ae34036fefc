"""Parameters of the fluctuating band model, validated on construction."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

__all__ = ["BandParams", "GEOMETRIES", "REFRESH_MODES", "SOLVERS"]

#: Cell geometries: ``straight`` (linear split-bottom cell) and ``cylinder`` (cost times r²).
GEOMETRIES = ("straight", "cylinder")
#: Which sites an event refreshes: the path and its 8 neighbours (the default), or the path only.
REFRESH_MODES = ("path+neighbours", "path")
#: Minimal-path solvers.  Both are exact (the true minimum over all 8-connected paths):
#: ``exact`` is the fast pruned row-sweep solver, ``dijkstra`` the plain binary-heap Dijkstra
#: kept as the speed baseline.
SOLVERS = ("exact", "dijkstra")


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_real(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class BandParams:
    """Parameters of one band-model ensemble (lattice units, a = 1).

    Parameters
    ----------
    H : int
        Number of rows (the reduced height H̃ = H/a), ``H >= 2``.  Row ``z = 0`` is the bottom,
        ``z = H - 1`` the free surface.
    W : int or None
        Number of columns ``y = 0 .. W-1`` (``W >= 3``); ``None`` gives ``4 * H``.  The side
        walls are closed: a path never leaves the lattice.  The split is column ``W // 2``.
    geometry : {"straight", "cylinder"}
        ``straight``: the site cost is ``c = mu_eff * p(z)`` with ``p(z) = H - z - 1/2``.
        ``cylinder``: ``c = mu_eff * p(z) * r**2`` with ``r = R_tilde + (y - W // 2)``.
    R_tilde : float or None
        Radius of the split (lattice units) in the cylindrical cell; must exceed ``W // 2`` so
        that ``r > 0`` on every column.  ``None`` gives ``float(W)`` for the cylinder.  Ignored
        (stored as ``None``) for the straight cell.
    m_p, sigma_p : float
        Preparation distribution ``P_p = G(m_p, sigma_p)``: a Gaussian restricted to
        ``mu_eff >= 0`` (``sigma_p >= 0``; ``sigma_p = 0`` is the point mass at ``max(m_p, 0)``).
    m_r, sigma_r : float
        Refresh distribution ``P_r = G(m_r, sigma_r)``, same conventions.
    delta : float
        Displacement of the moving side per event (lattice units), ``> 0``.  It is also the
        local strain δ/a that every site on the event's path accumulates.
    refresh : {"path+neighbours", "path"}
        Sites refreshed after each event: the path and its 8 neighbours (default: the paper's
        "changes its properties in the vicinity of the yielding path", and the mode that
        reproduces its transient), or the path only.
    gamma0 : float
        Strain-dependent refresh (``>= 0``): a refreshed value is drawn from ``P_p`` with
        probability ``exp(-gamma_loc / gamma0)``, else from ``P_r``; ``gamma_loc`` is the
        site's accumulated local strain including the current event.  ``0`` switches it off
        (always ``P_r``).
    R : int
        Number of independent realizations, ``>= 1``.
    T : int
        Number of events per realization, ``>= 1``.
    solver : {"exact", "dijkstra"}
        Minimal-path solver; both are exact (see :data:`SOLVERS`).
    surface_hist : bool
        Record, per event, the ensemble histogram of the path's top-row column.
    bulk_every : int
        ``0`` = off; else at every ``bulk_every``-th event record, per row, the ensemble
        histogram of the path's boundary column (see :class:`bandmodel.BandResult`).
    snapshot_events : tuple of int
        Events (``0 <= n <= T``; 0 = the prepared state) after which ``mu_eff`` of realization 0
        is stored.
    zone_stats : bool
        Keep the final ``mu_eff`` and ``gamma_loc`` fields of all realizations.
    """

    H: int = 30
    W: int | None = None
    geometry: str = "straight"
    R_tilde: float | None = None
    m_p: float = 1.5
    sigma_p: float = 0.85
    m_r: float = 0.8
    sigma_r: float = 0.2
    delta: float = 1.0
    refresh: str = "path+neighbours"
    gamma0: float = 0.0
    R: int = 100
    T: int = 1000
    solver: str = "exact"
    surface_hist: bool = True
    bulk_every: int = 0
    snapshot_events: tuple = ()
    zone_stats: bool = False

    def __post_init__(self):
        def bad(name, allowed):
            raise ValueError(
                f"BandParams.{name} = {getattr(self, name)!r} is invalid: allowed {allowed}"
            )

        if not _is_int(self.H) or self.H < 2:
            bad("H", "an integer >= 2")
        if self.W is None:
            object.__setattr__(self, "W", 4 * self.H)
        if not _is_int(self.W) or self.W < 3:
            bad("W", "an integer >= 3 (or None for 4*H)")
        if self.geometry not in GEOMETRIES:
            bad("geometry", f"one of {GEOMETRIES}")
        if self.geometry == "cylinder":
            if self.R_tilde is None:
                object.__setattr__(self, "R_tilde", float(self.W))
            if not _is_real(self.R_tilde) or self.R_tilde <= self.W // 2:
                bad("R_tilde", f"a finite float > W//2 = {self.W // 2} (so that r > 0)")
            object.__setattr__(self, "R_tilde", float(self.R_tilde))
        else:
            if self.R_tilde is not None and not (_is_real(self.R_tilde) and self.R_tilde > 0):
                bad("R_tilde", "None or a finite float > 0 (ignored for the straight cell)")
            object.__setattr__(self, "R_tilde", None)
        for name in ("m_p", "m_r"):
            if not _is_real(getattr(self, name)):
                bad(name, "a finite real number")
        for name in ("sigma_p", "sigma_r"):
            if not _is_real(getattr(self, name)) or getattr(self, name) < 0:
                bad(name, "a finite real number >= 0")
        if not _is_real(self.delta) or self.delta <= 0:
            bad("delta", "a finite real number > 0")
        if self.refresh not in REFRESH_MODES:
            bad("refresh", f"one of {REFRESH_MODES}")
        if not _is_real(self.gamma0) or self.gamma0 < 0:
            bad("gamma0", "a finite real number >= 0 (0 = off)")
        if not _is_int(self.R) or self.R < 1:
            bad("R", "an integer >= 1")
        if not _is_int(self.T) or self.T < 1:
            bad("T", "an integer >= 1")
        if self.solver not in SOLVERS:
            bad("solver", f"one of {SOLVERS}")
        for name in ("surface_hist", "zone_stats"):
            if not isinstance(getattr(self, name), bool):
                bad(name, "True or False")
        if not _is_int(self.bulk_every) or self.bulk_every < 0:
            bad("bulk_every", "an integer >= 0 (0 = off)")
        try:
            snaps = tuple(self.snapshot_events)
        except TypeError:
            bad("snapshot_events", f"a sequence of integers in [0, T={self.T}]")
        if not all(_is_int(e) and 0 <= e <= self.T for e in snaps):
            bad("snapshot_events", f"a sequence of integers in [0, T={self.T}]")
        object.__setattr__(self, "snapshot_events", tuple(sorted(set(snaps))))

    @property
    def split(self) -> int:
        """Column of the bottom split site, ``W // 2``."""
        return self.W // 2

    @property
    def bulk_events(self) -> tuple:
        """1-based events at which bulk histograms are recorded (empty when off)."""
        if self.bulk_every == 0:
            return ()
        return tuple(range(self.bulk_every, self.T + 1, self.bulk_every))

    @classmethod
    def allowed_keys(cls) -> tuple:
        """Names of all parameters."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, d: dict) -> BandParams:
        """Build from a mapping (e.g. a parsed TOML table); unknown keys raise ValueError."""
        allowed = cls.allowed_keys()
        unknown = sorted(set(d) - set(allowed))
        if unknown:
            raise ValueError(
                f"BandParams: unknown key(s) {unknown}; allowed keys: {', '.join(allowed)}"
            )
        kw = dict(d)
        if "snapshot_events" in kw and kw["snapshot_events"] is not None:
            kw["snapshot_events"] = tuple(kw["snapshot_events"])
        return cls(**kw)

    def to_dict(self) -> dict:
        """Plain dict of all parameters (``None`` values omitted, so it is valid TOML)."""
        d = asdict(self)
        d["snapshot_events"] = list(self.snapshot_events)
        return {k: v for k, v in d.items() if v is not None}
