"""The parts snapshots, mu and bulk of :func:`analysis.band.reproduce.reproduce` (one big run)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.band.plot import new_figure
from analysis.band.profiles import quarter_circle
from analysis.band.reproduce.cases import _case_row, _colors, _params, _run_case, _save, _write
from analysis.band.reproduce.scales import PAPER, Report, Scale


def _part_big(sc: Scale, seed, prog, out: Path, rep: Report, parts, size_cases=None):
    H, T = sc.H_big, sc.T_big
    snap = sorted({0, *np.unique(np.rint(np.geomspace(1, T, 120)).astype(int)).tolist()})
    p = _params(sc, H, T, sc.R_big, snapshot_events=tuple(snap), zone_stats=True,
                bulk_every=max(1, T // 200))
    c = _run_case(f"big_H{H}", p, seed + 4000, 1 if sc.R_big < 8 else 4, sc.n_bins, prog)
    brun = c.run
    _write(rep, out, "big_run", pd.DataFrame([_case_row(c)]))
    if "snapshots" in parts:
        _big_snapshots(brun, H, out, rep)
    if "mu" in parts:
        _big_mu(brun, H, out, rep)
    if "bulk" in parts:
        runs = [(c.run.H, c.run) for c in (size_cases or [])] + [(H, brun)]
        _big_bulk(runs, out, rep)


def _big_snapshots(brun, H: int, out: Path, rep: Report) -> None:
    """μ_eff snapshots of realization 0 at γ ≈ 0, 0.5, 2.5 and the end (``snapshots.*``)."""
    st = brun.stationary
    snaps = brun.snapshots()
    g_all = brun.gamma()
    targets = [("0 (preparation)", 0)]
    for g in (0.5, 2.5):
        e = min((e for e in snaps if e > 0), key=lambda e, g=g: abs(g_all[e - 1] - g))
        targets.append((f"{g_all[e - 1]:.2f} (target {g})", e))
    last = max(snaps)
    targets.append((f"{g_all[last - 1]:.3g} (end of run, stationary)", last))
    rows = []
    fig, axes = new_figure(2, 2, width=5.0, height=4.2)
    half = min(brun.W // 2, int(max(6 * st.w, H / 4)))
    y_lo, y_hi = int(round(st.y0)) - half, int(round(st.y0)) + half
    z = np.arange(H) + 0.5
    for ax, (lab, e) in zip(axes.ravel(), targets, strict=True):
        field_ = np.asarray(snaps[e])
        im = ax.imshow(field_[:, max(0, y_lo):y_hi + 1], origin="lower", aspect="auto",
                       extent=(max(0, y_lo) - 0.5, min(brun.W - 1, y_hi) + 0.5, 0, H),
                       cmap="viridis", vmin=0, vmax=2.5)
        w_now = brun.fit(e).w if e > 0 else brun.fit(1).w
        changed = (field_ != np.asarray(snaps[0]))[:, max(0, y_lo):y_hi + 1]
        if changed.any():
            ax.contour(np.arange(max(0, y_lo), max(0, y_lo) + changed.shape[1]), z,
                       changed.astype(float), levels=[0.5], colors="red",
                       linewidths=0.7)
        for sgn in (-1, 1):
            ax.plot(st.y0 + sgn * w_now * quarter_circle(z / H), z, "w--", lw=1)
            ax.plot(st.y0 + sgn * st.w * quarter_circle(z / H), z, "w:", lw=0.8)
        ax.set_title(f"event {e}, γ = {lab}", fontsize=9)
        ax.set_ylabel("z (a)")
        ax.set_xlabel("y (lattice units a)")
        fig.colorbar(im, ax=ax, label="μ_eff", pad=0.01)
        rows.append({"event": e, "gamma": float(g_all[e - 1]) if e else 0.0,
                     "label": lab, "w_lattice": w_now})
        np.save(out / f"snapshot_event{e}.npy", field_)
    fig.suptitle(f"μ_eff snapshots of one realization, H̃={H}, P_p=G(1.5,0.85), "
                 f"P_r=G(0.8,0.2); white dashed: y0 ± w of this event (quarter-circle "
                 f"shape), dotted: stationary;\nred: sites refreshed since the preparation",
                 fontsize=9)
    _write(rep, out, "snapshots", pd.DataFrame(rows))
    _save(rep, fig, out / "snapshots.png")


def _big_mu(brun, H: int, out: Path, rep: Report) -> None:
    """Statistics and histogram of the final μ_eff inside and outside the zone."""
    zs = brun.zone_mu_stats()
    zs_out = zs.reset_index()
    _write(rep, out, "zone_mu", zs_out)
    rep.numbers["<mu_eff> in zone"] = float(zs.loc["zone", "mu_mean"])
    rep.numbers["std mu_eff in zone"] = float(zs.loc["zone", "mu_std"])
    rep.numbers["std over realizations of zone-mean mu_eff"] = float(
        zs.loc["zone", "mu_mean_spread"])
    if "zone_visited" in zs.index:
        rep.numbers["<mu_eff> refreshed zone sites"] = float(zs.loc["zone_visited", "mu_mean"])
        rep.numbers["std mu_eff refreshed zone sites"] = float(
            zs.loc["zone_visited", "mu_std"])
    fig, axes = new_figure(1, 1, width=5.5, height=3.8)
    ax = axes[0, 0]
    mu = np.asarray(brun.result.mu_final, float)
    mask = np.broadcast_to(brun.zone_mask(), mu.shape)
    ax.hist(mu[mask], bins=60, range=(0, 3), density=True, alpha=0.6, label="zone, end")
    ax.hist(mu[~mask], bins=60, range=(0, 3), density=True, histtype="step",
            label="outside zone, end")
    ax.axvline(PAPER["mu_mean"], color="k", ls=":", label="paper ⟨μ_eff⟩ = 0.83")
    ax.set_xlabel("μ_eff")
    ax.set_ylabel("density")
    ax.set_title(f"stationary μ_eff, H̃={H}: zone mean {zs.loc['zone', 'mu_mean']:.3f}, "
                 f"std {zs.loc['zone', 'mu_std']:.3f}", fontsize=9)
    ax.legend(fontsize=8)
    _save(rep, fig, out / "zone_mu.png")


def _big_bulk(runs, out: Path, rep: Report) -> None:
    """The stationary bulk profile w(z)/w_top of each run against the quarter circle."""
    frames = []
    fig, axes = new_figure(1, 1, width=5.0, height=4.4)
    ax = axes[0, 0]
    cols = _colors(len(runs))
    for (h, r), col in zip(runs, cols, strict=True):
        bw = r.bulk_widths("stationary")
        bw.insert(0, "H", h)
        bw.insert(1, "R", r.R)
        frames.append(bw)
        ok = bw[bw["fit_ok"]]
        dev = ok["w_over_w_top"] - ok["quarter_circle"]
        rms = float(np.sqrt(np.mean(dev**2)))
        rep.numbers[f"bulk: rms(w/w_top − quarter circle), H={h}, R={r.R}"] = rms
        ax.plot(ok["w_over_w_top"], ok["z_over_H"], "o-", ms=3, lw=0.8, color=col,
                label=f"H̃={h}, R={r.R} (rms dev {rms:.3f})")
    _write(rep, out, "bulk_profile", pd.concat(frames, ignore_index=True))
    zz = np.linspace(0, 1, 200)
    ax.plot(quarter_circle(zz), zz, "k--", lw=1.5, label="quarter circle")
    ax.set_xlabel("w(z) / w_top")
    ax.set_ylabel("z / H")
    ax.set_xlim(0, 1.3)
    ax.set_ylim(0, 1)
    ax.set_title("stationary bulk zone profile, P_p=G(1.5,0.85), P_r=G(0.8,0.2)",
                 fontsize=9)
    ax.grid(True, alpha=0.25)
    ax.legend(fontsize=7, loc="lower right")
    _save(rep, fig, out / "bulk_profile.png")
