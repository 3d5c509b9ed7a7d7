"""Motion realism's page block and figure, from the measured clips (``realism.py`` runs it)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from realism_data import ROWS, absent
from realism_frechet import vae_motion

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap import realism as R
from hrc_sim.human.mocap.styles import DEFAULT_MOTION


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "n/a"
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.2f}" if abs(x) < 10 else f"{x:.1f}"


def reach_count(syn: list[dict]) -> str:
    """How many reaches the synthetic sessions gave, for the section."""
    n = sum(len(s["measures"]["reaches"]) for s in syn)
    return f"{n} reaches in {len(syn)} sessions"


def clip_floor_range(real: list[dict]) -> str:
    """Real foot sliding with a floor fixed over each clip, min-max (cm/s), for the section."""
    v = [100 * c["measures"]["foot_sliding_walking_clip_floor"]["median"] for c in real]
    v = [x for x in v if np.isfinite(x)]
    return f"{min(v):.1f}-{max(v):.1f}" if v else "n/a"


NOT_HELD = {
    "walk_speed_median": "every walk of the cell is 1-2 m from rest to rest (median 1.2 m) and "
    "spends most of its time speeding up and slowing down, while four of the five real clips "
    "are cut from long walks (cruise); the like-for-like real figure is `131_01`, a "
    "start-walk-stop (0.87). A style keeps each walk's duration (no event may move), so the "
    "median speed of a walk is fixed by the task.",
    "step_length": "a step's pelvis path in a 1-2 m walk of 2-3 steps from rest to rest cannot "
    "reach a cruise step: the first and last steps are short. The v2 partners' cruise steps "
    "are 0.64-0.84 m (walk ratio 6.9 mm), the real ones 0.65-0.80.",
    "walk_ratio_mm": "as the step length: the short first and last steps of the cell's walks.",
    "reach_bell_r2": "the band is our reading of the literature, not a measurement; a reach "
    "first heads for the middle of the two alternatives and turns to the chosen one (the "
    "box-type cue, which a style must keep), and the trunk's bend and squat add to the hand's "
    "speed. Letting the trunk follow the hand's blend (`reach_sync`) lowered R^2 (0.87 -> "
    "0.85), so v2 keeps v1's reaches.",
}
"""Why a measure of v2 stays outside the real range (for the section)."""


def absent_note(real: list[dict], unmeasured: dict[str, str]) -> list[str]:
    """The section's lines on the measures some real clips cannot give and on the clips that
    give none (none of either: no lines)."""
    labels = {key: label for key, label, _, _ in ROWS}
    items = [f"- `{name}`: every measure: {why}." for name, why in unmeasured.items()]
    for c in real:
        by_reason: dict[str, list[str]] = {}
        for key, why in absent(c["measures"]).items():
            by_reason.setdefault(why, []).append(labels.get(key, key))
        items += [f"- `{c['name']}`: {'; '.join(keys)}: {why}." for why, keys in by_reason.items()]
    if not items:
        return []
    return ["", "Absent from the real ranges (measures a clip cannot give):", "", *items]


def _intro(versions: dict[str, dict], args: argparse.Namespace, real: list[dict],
           seconds: float) -> list[str]:
    """The block's heading and command, what was measured and the measures' definitions."""
    names = list(versions)
    n = len(versions[names[0]]["syn"])
    return [
        "## Motion realism: synthetic sessions against real mocap "
        "(`benchmarks/studies/realism.py`)",
        "",
        f"`python benchmarks/studies/realism.py --sessions {n} --motion {' '.join(names)}"
        + (f" --run {args.run}" if args.run else "") + "`"
        + f" ({seconds:.0f} s on the shared machine). Synthetic: the first {n} sessions of the "
        "default data set in each motion style (`hrc_sim.human.mocap.styles`; seed 0, generator "
        f"defaults, all eight partners; the default data set's motion is {DEFAULT_MOTION}; v2 "
        "is the style held to these figures, v1 the first one, with the same plans and phase "
        "events). Real: "
        + ", ".join(f"`{c['name']}`" for c in real)
        + " (CMU; gait measures from all of them, arm measures from the plain walks only, "
        "since `006_02` dribbles a ball). Both mapped onto the 17 keypoints, resampled to "
        "100 Hz and low-passed alike (gaussian, 20 ms); gait, sliding, derivative and trunk "
        "measures over walking frames only (pelvis faster than 0.5 m/s for 1 s or more). "
        "Definitions: `hrc_sim/human/mocap/realism.py`.",
        "",
        "- **Foot sliding**: per foot, the lowest of its ankle and toe joints in each frame; "
        "contact = within 2 cm of that foot's lowest height within 2 s around the frame (the "
        "CMU floors are not level: the lowest foot point rises 3-8 cm over a walk); the figure "
        "is the median horizontal speed of the lowest point over contact frames. Real feet "
        "roll (heel to toe) and carry suit jitter, so real sliding is not zero. With one floor "
        "per clip (1st percentile) instead: real " + clip_floor_range(real) + " cm/s.",
        "- **Steps**: a landing ends a stretch of 0.15 s or more with the toe joint faster "
        "than 0.3 m/s; a step is two landings of opposite feet 0.25-1.2 s apart; step length = the "
        "pelvis path over it. Walk ratio = step length / cadence, nearly constant over speed.",
        "- **Reaches**: hand-speed stretches above 0.15 m/s, split where the speed dips below "
        "half the smaller neighbouring peak, peaking above 0.4 m/s with the pelvis below "
        "0.25 m/s, extended to rest (both ends below a fifth of the peak), 0.3-2.5 s long and "
        "nearly straight; held to the motor-control literature (no real packaging clip): "
        "bell-shaped, peak about 1.8x the mean (minimum jerk: 1.875). The band edges are our "
        "reading. Synthetic: " + "; ".join(f"{m}: {reach_count(v['syn'])}"
                                           for m, v in versions.items()) + ".",
        "",
    ]


def _table(versions: dict[str, dict]) -> list[str]:
    """Each measure's real range and, per style, the synthetic median, its p10-p90 over
    sessions and whether it lies inside; then how many lie inside."""
    names = list(versions)
    first = versions[names[0]]
    cols = " | ".join(f"{m} (p10-p90 over sessions) | in" for m in names)
    lines = [f"| measure | unit | real range | from | {cols} |",
             "| --- | --- | --- | --- | " + " | ".join("--- | ---" for _ in names) + " |"]
    by_key = {m: {r["key"]: r for r in v["rows"]} for m, v in versions.items()}
    for r in first["rows"]:
        lo, hi = r["real"]
        cells = []
        for m in names:
            q = by_key[m].get(r["key"])
            if q is None:
                cells.append("n/a | n/a")
                continue
            s_lo, s_hi = q["synthetic_p10_p90"]
            mark = {True: "yes", False: "**no**", None: "n/a"}[q["inside"]]
            cells.append(f"{_fmt(q['synthetic'])} ({_fmt(s_lo)}-{_fmt(s_hi)}) | {mark}")
        lines.append(f"| {r['label']} | {r['unit']} | {_fmt(lo)}-{_fmt(hi)} | {r['clips']} | "
                     + " | ".join(cells) + " |")
    lines.append("")
    counts = ", ".join(f"{m}: {sum(1 for r in v['rows'] if r['inside'])} of {len(v['rows'])}"
                       for m, v in versions.items())
    lines.append(f"Inside the real (or literature) range: {counts}.")
    return lines


def _outside(versions: dict[str, dict]) -> list[str]:
    """Where v2 stays outside the real range, and why (:data:`NOT_HELD`)."""
    lines: list[str] = []
    if "v2" in versions:
        out = [r for r in versions["v2"]["rows"] if r["inside"] is False]
        if out:
            lines.append("")
            lines.append("Where v2 stays outside, and why:")
            lines.append("")
            for r in out:
                why = NOT_HELD.get(r["key"], "not explained yet (a regression of v2?).")
                lines.append(f"- **{r['label']}**: {why}")
    return lines


def _frechet(versions: dict[str, dict], run: Path | None) -> list[str]:
    """The Fréchet distances in the VAE's latent space: the first style's, then the others'."""
    names = list(versions)
    fd = versions[names[0]]["fd"]
    lines: list[str] = []
    if "skipped" in fd:
        lines.append(f"Fréchet distance in the VAE's latent space: skipped, {fd['skipped']}.")
    else:
        lines.append(
            f"Fréchet distance of {names[0]} (VAE `{fd['vae']}`, latent {fd['latent_dim']}, "
            f"{fd['synthetic_windows']} synthetic and {fd['real_windows']} real walking "
            "windows): the real range is each "
            "real clip's distance to the other real clips' windows; the synthetic value, per real "
            "clip, the median over the eight partners of as many of one partner's windows' "
            "distance to the same clips (mean of 5 draws); the table gives its median and its "
            "range over the clips. "
            f"All synthetic against all real: {fd['all_synthetic_vs_all_real']:.1f}; train "
            f"against test partners (synthetic only): {fd['train_vs_test_partners']:.1f}. Real "
            "windows are placed where synthetic walks are (pelvis and heading of a drawn "
            "synthetic window) and their floor moved to the synthetic floor; differences of "
            "rig (where a rig puts its spine and clavicle joints) count into the real range.")
    for m in names[1:]:
        fdm = versions[m]["fd"]
        if "skipped" not in fdm:
            lines.append("")
            lines.append(
                f"Fréchet distance of {m}: per real clip {fdm['synthetic_median']:.1f} "
                f"({fdm['synthetic_range'][0]:.1f}-{fdm['synthetic_range'][1]:.1f}); all "
                f"synthetic against all real: {fdm['all_synthetic_vs_all_real']:.1f}; train "
                f"against test partners: {fdm['train_vs_test_partners']:.1f} (the VAE was "
                f"trained on {vae_motion(run)} windows).")
    return lines


def markdown(versions: dict[str, dict], args: argparse.Namespace, real: list[dict],
             seconds: float, figure: str = "results/realism.png",
             unmeasured: dict[str, str] | None = None) -> str:
    """The page's block (``figure``: the link to the figure; ``unmeasured``: the real
    clips left out, and why)."""
    lines = [*_intro(versions, args, real, seconds), *_table(versions)]
    lines += absent_note(real, unmeasured or {})
    lines += [*_outside(versions), "", *_frechet(versions, args.run)]
    lines += [
        "",
        "Reading the ranges: each real clip gives 3-7 steps and 3-4 s of walking, five clips "
        "of four people on three rigs, so a range is narrow where people are few. Where a rig "
        "puts its shoulder and hip joints moves the trunk pitch median by degrees (its swing "
        "does not); the contact share depends on how level a clip's floor is (hence the 2 s "
        "floor). The VAE was trained on synthetic windows only, and the real-to-real Fréchet "
        "distances include the differences between rigs.",
        "", f"![realism]({figure})"]
    return "\n".join(wrap_paragraphs(lines))


def wrap_paragraphs(lines: list[str], width: int = 100) -> list[str]:
    """Lines of prose wrapped at ``width`` (list items indented); tables and headings kept."""
    import textwrap

    out = []
    for line in lines:
        if not line or line.startswith(("|", "#", "!")):
            out.append(line)
        elif line.startswith("- "):
            out += textwrap.wrap(line, width, subsequent_indent="  ", break_on_hyphens=False)
        else:
            out += textwrap.wrap(line, width, break_on_hyphens=False)
    return out


COLORS = {"v1": "tab:orange", "v2": "tab:green"}


def _gait(ax: np.ndarray, real: list[dict], versions: dict[str, dict]) -> None:
    """Cadence and step length against speed: every step, and the real walk ratio's curve."""
    rs = [s for c in real for s in c["measures"]["steps"]]
    for a, key, ylabel in ((ax[0, 0], "cadence", "cadence [steps/min]"),
                           (ax[0, 1], "step_length", "step length [m]")):
        for m, v in versions.items():
            ss = [s for c in v["syn"] for s in c["measures"]["steps"]]
            a.scatter([s["speed"] for s in ss], [s[key] for s in ss], s=4, alpha=0.25,
                      color=COLORS.get(m, "tab:gray"), label=f"{m} ({len(ss)} steps)")
        a.scatter([s["speed"] for s in rs], [s[key] for s in rs], s=18, color="tab:blue",
                  label=f"real CMU walks ({len(rs)} steps)")
        vv = np.linspace(0.5, 2.0, 50)
        wr = float(np.median([r["walk_ratio"] for r in rs])) if rs else 0.0065
        curve = np.sqrt(60 * vv / wr) if key == "cadence" else np.sqrt(60 * vv * wr)
        a.plot(vv, curve, "k--", lw=0.8, label=f"real median walk ratio {wr * 1e3:.1f} mm")
        a.set_xlabel("walking speed over the step [m/s]")
        a.set_ylabel(ylabel)
        if key == "cadence":
            a.set_ylim(60, 210)
        a.legend(fontsize=7, loc="upper right" if key == "cadence" else "upper left")


def _speeds(a, groups: list[tuple]) -> None:
    """Histogram of the pelvis speed while moving, per group."""
    for group, color, label in groups:
        v = np.concatenate([R.pelvis_speed(c["motion"]) for c in group])
        if (v > R.MOVING_V).any():
            a.hist(v[v > R.MOVING_V], bins=np.linspace(0.2, 2.2, 41), density=True, alpha=0.4,
                   color=color, label=label)
    a.set_xlabel("pelvis speed on 0.1 s steps, above 0.2 m/s [m/s]")
    a.set_ylabel("density")
    a.legend(fontsize=7)


def _sliding(a, groups: list[tuple]) -> None:
    """Histogram of the lowest foot point's speed in contact, per group."""
    bins = np.linspace(0, 40, 41)
    for group, color, label in groups:
        v = np.concatenate([contact_speeds(c["motion"]) for c in group]) * 100
        if v.size:
            a.hist(np.clip(v, 0, 40), bins=bins, density=True, alpha=0.4, color=color,
                   label=f"{label} (median {np.median(v):.1f} cm/s)")
    a.set_xlabel("lowest foot point in contact: speed [cm/s], clipped at 40")
    a.set_ylabel("density")
    a.legend(fontsize=7)


def _contact(a, groups: list[tuple]) -> None:
    """The left foot's lowest point over the longest walk of each group."""
    for group, color, label in groups:
        bout = longest_bout(group)
        if bout is None:
            continue
        c, (f0, f1) = bout
        h, _ = R.lowest_foot_point(c["motion"], "l")
        t = np.arange(f1 - f0) / c["motion"].fps
        a.plot(t, 100 * h[f0:f1], color=color, label=f"{label} {c['name']}")
    a.axhline(100 * R.CONTACT_M, color="k", ls="--", lw=0.8, label="contact threshold 2 cm")
    a.set_xlim(0, 3)
    a.set_ylim(-1, 15)
    a.set_xlabel("time in the longest walk [s]")
    a.set_ylabel("left foot lowest point above its floor [cm]")
    a.legend(fontsize=7)


def _reaches(a, versions: dict[str, dict]) -> None:
    """The synthetic reaches' hand-speed profiles against minimum jerk."""
    tau = np.linspace(0, 1, 101)
    for m, v in versions.items():
        profiles = [r["profile"] for c in v["syn"] for r in c["measures"]["reaches"]]
        if profiles:
            p = np.array(profiles)
            color = COLORS.get(m, "tab:gray")
            a.fill_between(tau, *np.percentile(p, [10, 90], axis=0), color=color, alpha=0.2,
                           label=f"{m} reaches p10-p90 ({len(p)})")
            a.plot(tau, np.median(p, axis=0), color=color, label=f"{m} median")
    a.plot(tau, R.min_jerk_speed(tau) / R.MIN_JERK_PEAK_OVER_MEAN, "k--",
           label="minimum jerk (peak/mean 1.875)")
    a.set_xlabel("time / reach duration")
    a.set_ylabel("hand speed / peak")
    a.legend(fontsize=7)


def _ranges(a, versions: dict[str, dict]) -> None:
    """Every measure of each style placed in its real range (0: real min, 1: max)."""
    rows0 = next(iter(versions.values()))["rows"]
    for i in range(len(rows0)):
        a.plot([0, 1], [i, i], color="tab:blue", lw=4, alpha=0.5)
    for k, (m, v) in enumerate(versions.items()):
        for i, r in enumerate(v["rows"]):
            lo, hi = r["real"]
            span = hi - lo if np.isfinite(hi - lo) and hi > lo else 1.0
            x = (r["synthetic"] - lo) / span
            a.plot([np.clip(x, -2, 3)], [i + 0.18 * k], "o" if k == 0 else "D",
                   color=COLORS.get(m, "tab:gray"), mec="k" if r["inside"] else "r", ms=5,
                   label=m if i == 0 else None)
    a.set_yticks(range(len(rows0)))
    a.set_yticklabels([r["label"] for r in rows0], fontsize=7)
    a.invert_yaxis()
    a.set_xlim(-2.1, 3.1)
    a.axvline(0, color="k", lw=0.5)
    a.axvline(1, color="k", lw=0.5)
    a.legend(fontsize=7, loc="lower right")
    a.set_xlabel("synthetic, in real ranges (0 = real min, 1 = max; red edge = outside)")


def plot(real: list[dict], versions: dict[str, dict], dest: O.Outputs) -> Path:
    """The figure (``realism.png`` in ``dest``): gait against speed, speed and sliding
    histograms, a contact trace, reach profiles and every measure within its real range, one
    colour per motion style."""
    plt = pyplot()
    fig = plt.figure(figsize=(18, 8.5), layout="constrained")
    grid = fig.add_gridspec(2, 4, width_ratios=[1, 1, 1, 1.1])
    ax = np.array([[fig.add_subplot(grid[r, c]) for c in range(3)] for r in range(2)])
    groups = [(real, "tab:blue", "real")] + [(v["syn"], COLORS.get(m, "tab:gray"), m)
                                             for m, v in versions.items()]
    _gait(ax, real, versions)
    _speeds(ax[0, 2], groups)
    _sliding(ax[1, 0], groups)
    _contact(ax[1, 1], groups)
    _reaches(ax[1, 2], versions)
    _ranges(fig.add_subplot(grid[:, 3]), versions)
    fig.suptitle("Motion realism: synthetic sessions (" + ", ".join(
        f"{m} {COLORS.get(m, 'tab:gray')[4:]}" for m in versions)
        + ") against real CMU walks (blue)", fontsize=10)
    path = dest.save_fig(fig, "realism.png")
    plt.close(fig)
    return path


def longest_bout(group: list[dict]) -> tuple[dict, tuple[int, int]] | None:
    """The clip of ``group`` with the longest walking bout, and that bout's frames (None: no
    clip of the group walks)."""
    return max(((c, b) for c in group for b in R.walking_bouts(c["motion"])),
               key=lambda cb: cb[1][1] - cb[1][0], default=None)


def contact_speeds(m: R.Motion) -> np.ndarray:
    """Horizontal speeds of the lowest foot point over contact frames while walking (plot)."""
    walk = R.walking_mask(m)
    out = []
    for side in R.FEET:
        height, speed = R.lowest_foot_point(m, side)
        out.append(speed[(height < R.CONTACT_M) & walk])
    return np.concatenate(out)
