"""Episodes' safety figures summed up: what ``evaluate --mode physics`` writes under ``"safety"``.

:func:`summarize_safety` adds up the per-episode :class:`hrc_sim.robot.safety.SafetyFigures`
of the safety monitor (docs/design.md §18), with the contacts while the robot moved and those
of the person into a still robot apart.
"""

from __future__ import annotations

import numpy as np


def summarize_safety(figures: list[dict]) -> dict[str, float | int]:
    """Episode figures (:meth:`SafetyFigures.as_dict`) summed up: the smallest and the mean
    minimum separation, mean times below the bands, episodes with a contact, the contacts while
    the robot moved (``contacts``) and those of the person into a still robot apart, those over
    the force or speed limit, the peak force (and over the limit), episodes below S_p and all
    violations, the layer's holds (count, ``hold_s`` in all)."""
    if not figures:
        return {"episodes": 0}
    col = {k: np.array([f[k] for f in figures], dtype=float) for k in figures[0]}
    total = {k: int(v.sum()) for k, v in col.items()}
    return {"episodes": len(figures),
            "min_separation_m": float(col["min_separation_m"].min()),
            "mean_min_separation_m": float(col["min_separation_m"].mean()),
            "mean_below_0_5_s": float(col["below_0_5_s"].mean()),
            "mean_below_0_2_s": float(col["below_0_2_s"].mean()),
            "episodes_with_contact": int((col["contacts"] > 0).sum()),
            "contacts": total["contacts"] - total["still_contacts"],
            "person_into_still_robot": total["still_contacts"],
            "all_contacts": total["contacts"],
            "contacts_over_force_limit": total["contacts_over_force_limit"],
            "contacts_over_speed_limit": total["contacts_over_speed_limit"],
            "peak_contact_force_n": float(col["peak_contact_force_n"].max()),
            "peak_force_ratio": float(col["peak_force_ratio"].max()),
            "still_peak_force_n": float(col["still_peak_force_n"].max()),
            "holds": total["holds"], "hold_s": float(col["hold_s"].sum()),
            "episodes_below_protective": int((col["ssm_violations"] > 0).sum()),
            "ssm_violations": int(col["ssm_violations"].sum()),
            "mean_ssm_violation_s": float(col["ssm_violation_s"].mean()),
            "max_tcp_speed_m_s": float(col["max_tcp_speed_m_s"].max())}
