"""A whole run: zone profiles, w(γ), density(γ), S(γ) and Θ_av(γ) from a trajectory.

:class:`ShearSeries` walks a trajectory once (consecutive frames, optionally every k-th; only
the grains of the flowing types ``params.types``; no frame before ``params.shear_start``) and

1. bins the incremental displacement of every frame pair (surface layer, and horizontal
   slices) and takes its zone width and centre (w, y0 per pair;
   :func:`~analysis.observables.profiles.fit_zone`, the standard deviation of dD/dy),
   corrected for the bin width (``params.bin_correction``); the error of w is its
   pair-to-pair scatter (:func:`width_scatter`) with the propagated per-bin error
   (``w_fit_err``) in quadrature; with
   ``params.profile = "cumulative"`` the fitted profile is the displacement since the first
   frame instead;
2. fits the *stationary zone* ``(y0_s, w_s)`` to the surface increment profile averaged over
   the last ``stationary_fraction`` of the pairs (or takes it from ``params.stationary_zone``);
3. accumulates the strain γ with :func:`cumulative_strain` (zone strain of the cumulative
   displacement profile), from γ0 at the first frame (the strain since the recorded shear
   start, :func:`~analysis.observables.transient.pre_shear_strain`); an increment is placed at
   the strain of its midpoint, a cumulative profile at that of its end;
4. per frame: the packing fraction profile across the cell in ``density_z`` and its value in
   the zone centre ``|y − y0_s| < zone_halfwidth`` (overlap-weighted bins of width d/4),
   and the packing fraction against height over the whole cell (bins d/2);
   for multisphere grains the rod axes, and S, Θ_av of the rods whose centre lies in the zone
   centre region and in ``density_z``; no packing fraction (NaN) when
   ``params.complete_dump`` is False (a surface dump, which lacks the grains below the top);
5. fits the exponential relaxation of w, density, S and Θ_av against γ.

The definitions and their measured justification: :doc:`/science/definitions`.
Lengths in :class:`CellParams` that are given "in d" are multiplied by ``d``.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Iterable
from dataclasses import asdict

import numpy as np
import pandas as pd

from analysis.io.frame import DumpFormatError, check_finite
from analysis.io.rundir import RUN_JSON_KEYS, flatten_run_json
from analysis.observables._base import Observable
from analysis.observables.cell import CellParams, check_diameter
from analysis.observables.orientation import (
    Nematic,
    axes_from_local_frame,
    axes_from_spheres,
    cylinder_tangent,
)
from analysis.observables.packing import PackingProfile, RadialPackingProfile
from analysis.observables.profiles import (
    CylinderProfile,
    StraightProfile,
    _frame_args,
    cumulative_strain,
    fit_zone,
    frame_column,
    match_displacements,
    surface_height,
)
from analysis.observables.relax import RelaxFit, fit_relaxation
from analysis.observables.transient import CumulativeDisplacement, keep_types, pre_shear_strain


class NonFiniteFrameWarning(UserWarning):
    """A frame with non-finite values was skipped (``skip_nonfinite``)."""


logger = logging.getLogger(__name__)

__all__ = ["CellParams", "NonFiniteFrameWarning", "RUN_JSON_KEYS", "SCATTER_HALF_WINDOW",
           "ShearSeries", "flatten_run_json", "width_scatter"]

#: Neighbours on each side of a pair in :func:`width_scatter`.
SCATTER_HALF_WINDOW = 5


def width_scatter(w, half=SCATTER_HALF_WINDOW) -> np.ndarray:
    """The pair-to-pair scatter of a width series: the error of a single pair's width.

    A single frame pair's width scatters about the run's w(γ) by several times its
    propagated per-bin error (the grains of neighbouring bins and of consecutive pairs move
    together, the zone itself fluctuates; measured by ``splitbottom bench estimator
    --noise``).  For every finite ``w[k]``: the residual of each finite ``w[j]`` from the mean
    of its ``half`` finite neighbours on each side (itself left out; scaled by
    ``m / (m + 1)`` for ``m`` neighbours, so that white noise of variance σ² gives σ²), then
    the root mean of those squared residuals over ``j`` within ``half`` finite positions of
    ``k``.  A slow trend (the transient) is followed by the running mean; what it cannot
    see is an offset of the whole run from the ensemble (see :doc:`/science/definitions`).

    Parameters
    ----------
    w : array_like, shape (K,)
        Widths of consecutive pairs (NaN for failed fits, skipped).
    half : int
        Neighbours on each side (>= 1).

    Returns
    -------
    numpy.ndarray, shape (K,)
        The scatter at each pair; NaN where ``w`` is NaN or fewer than 3 widths are finite.
    """
    if int(half) < 1:
        raise ValueError(f"width_scatter: half must be >= 1, got {half}")
    half = int(half)
    w = np.asarray(w, dtype=float)
    out = np.full(w.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(w))
    if idx.size < 3:
        return out
    v = w[idx]
    n = v.size
    c1 = np.concatenate([[0.0], np.cumsum(v)])
    pos = np.arange(n)
    lo, hi = np.maximum(pos - half, 0), np.minimum(pos + half + 1, n)
    m = hi - lo - 1  # neighbours, itself left out
    nb_mean = (c1[hi] - c1[lo] - v) / m
    r2 = (v - nb_mean) ** 2 * m / (m + 1)
    c2 = np.concatenate([[0.0], np.cumsum(r2)])
    out[idx] = np.sqrt((c2[hi] - c2[lo]) / (hi - lo))
    return out


class ShearSeries(Observable):
    """Profiles, widths, strain, density and rod order of a whole run.

    Parameters
    ----------
    params : CellParams

    Examples
    --------
    >>> series = ShearSeries(CellParams("straight", d=2e-3, timestep=1e-5,
    ...                                 speed=0.02)).compute(analysis.read("dump.*"))
    >>> series.widths, series.density, series.relaxation
    """

    def __init__(self, params: CellParams):
        super().__init__()
        self.params = params
        #: frames skipped for non-finite values (``skip_nonfinite``): frame index, timestep,
        #: file
        self.skipped_frames: list[dict] = []

    # ------------------------------------------------------------------ compute
    def compute(self, trajectory, progress: Callable[[Iterable], Iterable] | None = None,
                local=None, local_names: dict | None = None,
                skip_nonfinite: bool = False) -> ShearSeries:
        """Analyse every (every-th) frame of ``trajectory``.

        Parameters
        ----------
        trajectory : sequence of frames
            ``analysis.read(...)`` result; frames need ``id``, positions and ``radius``
            (``mol`` or ``id_multisphere`` for rods).
        progress : callable, optional
            Wraps the frame iterable (e.g. ``tqdm``) to show progress.
        local : sequence of frames, optional
            A ``dump local`` of ``compute multisphere`` (``analysis.read(..., format="local")``);
            rod axes and centres of a frame come from its local frame of the same timestep
            (:func:`axes_from_local_frame`) instead of the sphere centres.
        local_names : dict, optional
            Column names passed to :func:`axes_from_local_frame` (``ex``, ``ey``, ``ez``,
            ``inertia``, ``body_id``, ``xcm``).
        skip_nonfinite : bool
            Skip a frame with NaN/inf positions, velocities or radii with a
            :class:`NonFiniteFrameWarning` instead of raising the
            :class:`~analysis.io.frame.DumpFormatError` that names it.

        Raises
        ------
        ValueError
            Fewer than two frames, missing columns, or no stationary zone could be fitted.
        """
        p = self.params
        frames = trajectory[:: int(p.every)] if p.every > 1 else trajectory
        n_frames = len(frames)
        if n_frames < 2:
            raise ValueError(f"need at least 2 frames for displacement profiles, got {n_frames}")
        self._local = None
        if local is not None:
            self._local = (local, {int(t): i for i, t in enumerate(local.timesteps)},
                           dict(local_names or {}))
        prev = None
        frame_rows, pair_rows, increments = [], [], []
        profiles: dict[str, list] = {}
        skipped = before = 0
        self.skipped_frames = []
        for index, frame in enumerate(progress(frames) if progress else frames):
            try:
                check_finite(frame, index * int(p.every))
            except DumpFormatError as exc:
                if not skip_nonfinite:
                    raise
                self.skipped_frames.append({"frame": index * int(p.every),
                                            "timestep": frame.timestep, "file": frame.source})
                warnings.warn(f"{exc}: frame skipped (--skip-nonfinite)", NonFiniteFrameWarning,
                              stacklevel=2)
                continue
            if p.shear_start is not None and frame.timestep < p.shear_start:
                before += 1  # before the drive started: not part of the transient
                continue
            frame = keep_types(frame, p.types)
            if frame.n == 0:  # e.g. before insertion, or only base grains: nothing to analyse
                skipped += 1
                continue
            if prev is None:
                check_diameter(p.d, frame)
                self._setup(frame)
                profiles = {name: [] for name in self._layers}
            else:
                pair_rows.append(self._pair(prev, frame, profiles, increments))
            frame_rows.append(self._frame_observables(frame))
            prev = frame
        if before:
            logger.info("skipped %d frame(s) before the shear start (step %d)", before,
                        p.shear_start)
        if skipped:
            logger.warning("skipped %d frame(s) without particles%s", skipped,
                           "" if p.types is None else f" of types {p.types}")
        if len(frame_rows) < 2:
            kinds = "" if p.types is None else f" of the flowing types {p.types} (--types)"
            start = "" if p.shear_start is None else f" from the shear start {p.shear_start}"
            raise ValueError(f"need at least 2 frames with particles{kinds}{start}, got "
                             f"{len(frame_rows)} of {n_frames}")
        self._conclude(pair_rows, frame_rows, profiles, increments)
        return self

    def _setup(self, frame) -> None:
        p = self.params
        d = p.d
        box = frame.box
        rad = frame_column(frame, "radius")
        if rad is None:
            raise ValueError(f"the dump needs a 'radius' column; columns: {frame.columns}")
        pos = frame.positions()
        self.z_bottom = float(p.z_bottom) if p.z_bottom is not None else float(
            np.min(pos[:, 2] - rad))
        if p.geometry == "straight":
            lo, hi = box[1]
            self.axis_xy = None
        else:
            self.axis_xy = tuple(p.axis) if p.axis is not None else (
                float(box[0].mean()), float(box[1].mean()))
            reach = min(self.axis_xy[0] - box[0, 0], box[0, 1] - self.axis_xy[0],
                        self.axis_xy[1] - box[1, 0], box[1, 1] - self.axis_xy[1])
            lo, hi = 0.0, reach
        width = p.bin_width * d
        nb = max(2, int(round((hi - lo) / width)))
        self.edges = np.linspace(lo, hi, nb + 1)
        self.fine_edges = np.linspace(lo, hi, 4 * nb + 1)
        cls = StraightProfile if p.geometry == "straight" else CylinderProfile
        extra = {} if p.geometry == "straight" else {"centre": self.axis_xy}
        extra["bin_correction"] = p.bin_correction
        self._layers = {"surface": cls(self.edges, depth=p.surface_depth * d, **extra)}
        for lo_d, hi_d in p.slices:
            name = f"slice {lo_d:g}-{hi_d:g} d"
            self._layers[name] = cls(self.edges, layer="slice", z_range=(
                self.z_bottom + lo_d * d, self.z_bottom + hi_d * d), **extra)
        self.first_timestep = int(frame.timestep)
        self._cumulative = None
        self._surface_increments = []
        if p.profile == "cumulative":
            self._cumulative = CumulativeDisplacement(frame["id"], frame.positions(), rad)
        if p.density_z is not None:
            self.density_z = (self.z_bottom + p.density_z[0] * d,
                              self.z_bottom + p.density_z[1] * d)
        else:
            surface = float(np.median(
                _top_surface(pos, rad, self.fine_edges, p.geometry, self.axis_xy)))
            self.density_z = (self.z_bottom + 2 * d, surface - 2 * d)
            if not self.density_z[0] < self.density_z[1]:
                self.density_z = (self.z_bottom, surface)
        if p.geometry == "straight":
            self._packing = PackingProfile(self.fine_edges, axis="y",
                                           region={"z": self.density_z})
        else:
            self._packing = RadialPackingProfile(self.fine_edges, centre=self.axis_xy,
                                                 z_range=self.density_z)
        top = float(np.max(pos[:, 2] + rad)) + d
        nz = max(2, int(np.ceil((top - self.z_bottom) / (0.5 * d))))
        self.z_edges = np.linspace(self.z_bottom, self.z_bottom + nz * 0.5 * d, nz + 1)
        self._height = PackingProfile(self.z_edges, axis="z")
        self._warned_period = False
        self.mol_column = next((c for c in ("mol", "id_multisphere")
                                if frame_column(frame, c) is not None), None)
        if not p.complete_dump:
            logger.warning("%s: a surface dump (only the grains near the top): no packing "
                           "fraction is computed (phi NaN in density.csv, density_profiles.csv "
                           "and density_height.csv); phi needs the grains dump (the case's "
                           "output.dumps with \"bulk\")", frame.source)

    def _pair(self, f0, f1, profiles, increments) -> dict:
        p = self.params
        dt = (f1.timestep - f0.timestep) * p.timestep
        if dt <= 0:
            raise ValueError(f"frames must have increasing timesteps, got {f0.timestep} then "
                             f"{f1.timestep}")
        drive = (p.speed if p.geometry == "straight" else p.angular_velocity) * dt
        row = {"timestep0": f0.timestep, "timestep1": f1.timestep, "drive": drive}
        if (p.geometry == "straight" and f0.periodic[0] and not self._warned_period
                and abs(drive) > 0.4 * f0.lengths[0]
                and (self.mol_column or frame_column(f0, "ix") is None)):
            self._warned_period = True
            logger.warning(
                "the slider moves %.3g m between frames %d and %d, more than 0.4 of the x "
                "period %.3g m, and the displacements come from the minimum image (no usable "
                "image flags): fast grains are ambiguous; use dumps written more often",
                drive, f0.timestep, f1.timestep, f0.lengths[0])
        if self._cumulative is not None:
            self._accumulate(f0, f1, drive)
            row["timestep0"] = self.first_timestep
        for name, prof in self._layers.items():
            prof.compute_frames(f0, f1, drive)
            u, d_norm, d_err = self._relative(prof, dt)
            if name == "surface":
                increments.append(u)
                self._surface_increments.append(d_norm)
            if self._cumulative is not None:
                c = self._cumulative
                coord, z, _ = prof.grain_coordinates(c.start, c.disp)
                prof.compute_grains(coord, z, c.radius, c.along, c.drive)
                u, d_norm, d_err = self._relative(prof, (f1.timestep - self.first_timestep)
                                                  * p.timestep)
            fit = fit_zone(prof.centres, d_norm, d_err, bin_width=prof.fit_bin_width,
                           geometry=p.geometry)
            profiles[name].append((d_norm, d_err, u, prof.count))
            row.update({f"{name}: w": fit.w, f"{name}: w_err": fit.w_err,
                        f"{name}: y0": fit.y0, f"{name}: y0_err": fit.y0_err,
                        f"{name}: ok": fit.ok, f"{name}: reason": fit.reason,
                        f"{name}: n": prof.n_grains})
        return row

    def _relative(self, prof, dt):
        """Displacement, D and its error of a computed profile, relative to the fixed side."""
        p = self.params
        if p.geometry == "straight" and p.fixed_speed:
            u = prof.displacement - p.fixed_speed * dt
            drive_rel = prof._get("norm") - p.fixed_speed * dt
            return u, u / drive_rel, prof.displacement_err / abs(drive_rel)
        return prof.displacement, prof.normalised, prof.normalised_err

    def _accumulate(self, f0, f1, drive) -> None:
        """Add the pair's per-grain displacements to the cumulative record."""
        a = _frame_args(f0, f1)
        ids, start, disp = match_displacements(a["ids0"], a["pos0"], a["ids1"], a["pos1"],
                                               a["box"], a["periodic"], a["image0"],
                                               a["image1"])
        _, _, along = self._layers["surface"].grain_coordinates(start, disp)
        self._cumulative.add(ids, disp, along, drive)

    def _packing_fractions(self, frame, pos, rad, mol) -> tuple[np.ndarray, np.ndarray]:
        """(φ across the cell, φ against height) of a frame; NaN without a complete dump."""
        if not self.params.complete_dump:
            return (np.full(len(self.fine_edges) - 1, np.nan),
                    np.full(len(self.z_edges) - 1, np.nan))
        phi = self._packing.compute(pos, rad, frame.box, frame.periodic, mol=mol).phi.copy()
        if self.params.geometry == "straight":
            height = self._height.compute(pos, rad, frame.box, frame.periodic, mol=mol)
        else:
            reach = self.edges[-1]
            inside = np.hypot(pos[:, 0] - self.axis_xy[0], pos[:, 1] - self.axis_xy[1]) < reach
            height = self._height.compute(pos, rad, frame.box, frame.periodic, mol=mol,
                                          select=inside, area=np.pi * reach**2)
        return phi, height.phi.copy()

    def _frame_observables(self, frame) -> dict:
        pos = frame.positions()
        rad = frame["radius"]
        mol = frame[self.mol_column] if self.mol_column else None
        phi, phi_height = self._packing_fractions(frame, pos, rad, mol)
        row = {"timestep": frame.timestep, "phi_profile": phi, "phi_height": phi_height,
               "rods": None}
        if self._local is not None:
            traj, index, names = self._local
            if frame.timestep not in index:
                raise ValueError(f"the dump local has no frame at timestep {frame.timestep} "
                                 f"(it has {len(index)} frames)")
            _, centres, axes = axes_from_local_frame(traj[index[frame.timestep]], **names)
            lo, length = frame.box[:, 0], frame.lengths
            per = np.asarray(frame.periodic)
            centres = np.where(per, lo + np.mod(centres - lo, length), centres)
            row["rods"] = (centres, axes)
        elif mol is not None:
            bodies, centres, axes = axes_from_spheres(mol, pos, frame.box, frame.periodic)
            if np.any(np.isfinite(axes[:, 0])):
                row["rods"] = (centres, axes)
        return row

    def _conclude(self, pair_rows, frame_rows, profiles, increments) -> None:
        p = self.params
        d = p.d
        x = 0.5 * (self.edges[1:] + self.edges[:-1])
        n_pairs = len(pair_rows)
        y0_s, w_s, stat_fit = self._stationary_zone(x, n_pairs)
        gamma = cumulative_strain(x, np.array(increments), y0_s, w_s, p.geometry,
                                  p.gamma_accumulation)
        gamma0 = self._gamma_before_first_frame(gamma[0], pair_rows[0])
        gamma_frames = gamma0 + np.concatenate([[0.0], gamma])
        if p.profile == "cumulative":  # a profile since the start belongs to its end
            gamma_pairs = gamma_frames[1:]
        else:  # an increment belongs to the strain at its midpoint
            gamma_pairs = 0.5 * (gamma_frames[1:] + gamma_frames[:-1])
        widths = pd.DataFrame(pair_rows)
        widths.insert(2, "gamma [1]", gamma_pairs)
        for name in self._layers:  # the propagated error understates the pairs' scatter
            fit_err = widths[f"{name}: w_err"].to_numpy(float)
            widths[f"{name}: w_fit_err"] = fit_err
            widths[f"{name}: w_err"] = np.hypot(
                width_scatter(widths[f"{name}: w"].to_numpy(float)), fit_err)
        coord = "y" if p.geometry == "straight" else "r"
        du = "m" if p.geometry == "straight" else "rad"
        prof_rows = []
        for name, items in profiles.items():
            for k, (dn, de, u, n) in enumerate(items):
                prof_rows.append(pd.DataFrame({
                    "pair": k, "layer": name, "gamma [1]": gamma_pairs[k],
                    f"{coord} [m]": x, "D [1]": dn, "D_err [1]": de, f"u [{du}]": u,
                    "n [1]": n}))
        profile_table = pd.concat(prof_rows, ignore_index=True)
        # density: zone-centre value from overlap-weighted fine bins
        fine = 0.5 * (self.fine_edges[1:] + self.fine_edges[:-1])
        lo, hi = y0_s - p.zone_halfwidth * d, y0_s + p.zone_halfwidth * d
        overlap = np.clip(np.minimum(self.fine_edges[1:], hi)
                          - np.maximum(self.fine_edges[:-1], lo), 0, None)
        if self._packing.__class__ is RadialPackingProfile:
            overlap = overlap * fine  # annulus volume ∝ r dr
        if overlap.sum() <= 0:
            raise ValueError(f"the zone centre region [{lo:g}, {hi:g}] lies outside the cell")
        phi_prof = np.array([r["phi_profile"] for r in frame_rows])
        density = pd.DataFrame({
            "timestep": [r["timestep"] for r in frame_rows],
            "gamma [1]": gamma_frames,
            "phi_zone [1]": phi_prof @ overlap / overlap.sum(),
        })
        density_profiles = pd.DataFrame(phi_prof.T, columns=[
            f"phi [1] @ gamma={g:.4g}" for g in gamma_frames])
        density_profiles.insert(0, f"{coord} [m]", fine)
        height_profiles = pd.DataFrame(
            np.array([r["phi_height"] for r in frame_rows]).T,
            columns=[f"phi [1] @ gamma={g:.4g}" for g in gamma_frames])
        height_profiles.insert(0, "z [m]", 0.5 * (self.z_edges[1:] + self.z_edges[:-1]))
        order = None
        if any(r["rods"] is not None for r in frame_rows):
            rows = []
            for r, g in zip(frame_rows, gamma_frames, strict=True):
                rows.append(self._order_row(r, g, lo, hi))
            order = pd.DataFrame(rows)
        # unweighted: the scatter of w between pairs exceeds the per-fit errors, so the
        # parameter errors are scaled by the residuals (curve_fit absolute_sigma=False)
        relax = {"w [m]": fit_relaxation(widths["gamma [1]"], widths["surface: w"]),
                 "phi_zone [1]": fit_relaxation(density["gamma [1]"], density["phi_zone [1]"])}
        if order is not None:
            relax["S [1]"] = fit_relaxation(order["gamma [1]"], order["S [1]"])
            relax["theta_av [deg]"] = fit_relaxation(order["gamma [1]"],
                                                     order["theta_av [deg]"])
        self._set(widths=widths, profiles=profile_table, density=density,
                  density_profiles=density_profiles, height_profiles=height_profiles,
                  order=order, relax=relax,
                  stationary=(y0_s, w_s), stationary_fit=stat_fit, gamma=gamma_frames,
                  gamma0=gamma0, n_frames=len(frame_rows))

    def _stationary_zone(self, x, n_pairs):
        """(y0_s, w_s, fit): given, or fitted to the mean increment profile at the end."""
        p = self.params
        if p.stationary_zone is not None:
            y0_s, w_s = (float(v) for v in p.stationary_zone)
            stat_fit = None
        else:
            # the stationary zone is that of the increment profiles (also with the
            # cumulative option, whose late profiles still carry the transient)
            k0 = n_pairs - max(1, int(round(p.stationary_fraction * n_pairs)))
            stack = np.array(self._surface_increments[k0:])
            with warnings.catch_warnings(), np.errstate(invalid="ignore"):
                warnings.simplefilter("ignore", RuntimeWarning)  # bins empty in every pair
                mean = np.nanmean(stack, axis=0) if stack.size else stack
                sem = (np.nanstd(stack, axis=0, ddof=1) / np.sqrt(len(stack))
                       if len(stack) > 1 else None)
            # errors propagated from the standard error of the mean over the pairs
            stat_fit = fit_zone(x, mean, sem, bin_width=self._layers["surface"].fit_bin_width,
                                geometry=p.geometry)
            if not stat_fit.ok:
                raise ValueError(f"no stationary zone in the surface profile averaged over the "
                                 f"last {n_pairs - k0} pairs ({stat_fit.reason}); pass "
                                 f"--stationary-zone Y0 W")
            y0_s, w_s = stat_fit.y0, stat_fit.w
        return y0_s, w_s, stat_fit

    def _gamma_before_first_frame(self, first_gamma, first_row) -> float:
        """γ0: the strain between the recorded shear start and the first analysed frame.

        The drive runs at constant speed, so the drive before the first frame over the drive
        of the first pair is the ratio of their timestep spans.
        """
        p = self.params
        if p.shear_start is None or self.first_timestep <= p.shear_start:
            return 0.0
        span = first_row["timestep1"] - self.first_timestep
        return pre_shear_strain(first_gamma, span, self.first_timestep - p.shear_start)

    def _order_row(self, row, gamma, lo, hi) -> dict:
        base = {"timestep": row["timestep"], "gamma [1]": gamma}
        empty = {"S [1]": np.nan, "theta_av [deg]": np.nan, "theta_mean [deg]": np.nan,
                 "n_rods [1]": 0}
        if row["rods"] is None:
            return base | empty
        centres, axes = row["rods"]
        if self.params.geometry == "straight":
            c = centres[:, 1]
            flow = np.array([1.0, 0.0, 0.0])
        else:
            c = np.hypot(centres[:, 0] - self.axis_xy[0], centres[:, 1] - self.axis_xy[1])
            flow = None
        sel = ((c >= lo) & (c < hi) & (centres[:, 2] >= self.density_z[0])
               & (centres[:, 2] < self.density_z[1]) & np.isfinite(axes[:, 0]))
        if sel.sum() < 1:
            return base | empty
        if flow is None:
            flow = cylinder_tangent(centres[sel], self.axis_xy)
        nem = Nematic().compute(axes[sel], flow=flow)
        return base | {"S [1]": nem.S, "theta_av [deg]": nem.theta_av,
                       "theta_mean [deg]": nem.theta_mean, "n_rods [1]": nem.n_rods}

    # ------------------------------------------------------------------ results
    @property
    def widths(self) -> pd.DataFrame:
        """Per frame pair: timesteps, γ at the pair midpoint, and per layer w, y0, errors,
        the fit flag and reason, grains used."""
        return self._get("widths")

    @property
    def profiles(self) -> pd.DataFrame:
        """Long table of all normalised profiles (pair, layer, γ, coordinate, D, D_err, u, n)."""
        return self._get("profiles")

    @property
    def density(self) -> pd.DataFrame:
        """Per frame: timestep, γ, packing fraction in the zone centre."""
        return self._get("density")

    @property
    def density_profiles(self) -> pd.DataFrame:
        """Packing fraction profile across the cell (fine bins), one column per frame."""
        return self._get("density_profiles")

    @property
    def height_profiles(self) -> pd.DataFrame:
        """Packing fraction against height (bins d/2 from the bottom) over the whole cell
        (straight) or the disk of radius ``r_max`` (cylinder), one column per frame."""
        return self._get("height_profiles")

    @property
    def order(self) -> pd.DataFrame | None:
        """Per frame: timestep, γ, S, Θ_av, Θ_mean, rods used; None without multisphere."""
        return self._get("order")

    @property
    def relaxation(self) -> dict[str, RelaxFit]:
        """Exponential relaxation fits against γ, keyed by quantity."""
        return self._get("relax")

    @property
    def relaxation_table(self) -> pd.DataFrame:
        """The relaxation fits as a table (one row per quantity)."""
        return pd.DataFrame([{"quantity": k} | asdict(v) for k, v in self.relaxation.items()])

    @property
    def stationary_zone(self) -> tuple[float, float]:
        """(y0_s, w_s) [m] used for γ."""
        return self._get("stationary")

    @property
    def gamma(self) -> np.ndarray:
        """γ at each analysed frame (γ0 at the first, 0 at the recorded shear start)."""
        return self._get("gamma")

    @property
    def gamma0(self) -> float:
        """Strain before the first analysed frame (0 unless the frames start after
        ``CellParams.shear_start``)."""
        return self._get("gamma0")


def _top_surface(pos, rad, edges, geometry, axis_xy):
    if geometry == "straight":
        coord = pos[:, 1]
    else:
        coord = np.hypot(pos[:, 0] - axis_xy[0], pos[:, 1] - axis_xy[1])
    h = surface_height(coord, pos[:, 2], rad, edges)
    return h[np.isfinite(h)]
