"""The lab study's report: the pilot's Tables 6.1-6.3 beside the thesis', the directions of
effects, the robot's community metrics per condition, and what the pilot does not do."""

from __future__ import annotations

from studies.lab_study.protocol import (MEASURES, THESIS_TABLE_6_1, THESIS_TABLE_6_2,
                                        THESIS_TABLE_6_3)
from studies.lab_study.records import PilotResults

__all__ = ["format_report"]

_THESIS = {"robot": ("Table 6.1: effect of navigation strategy on robot behaviour",
                     THESIS_TABLE_6_1),
           "human": ("Table 6.2: effect of navigation strategy on human behaviour",
                     THESIS_TABLE_6_2),
           "group": ("Table 6.3: effect of navigation strategy on group behaviour",
                     THESIS_TABLE_6_3)}


def _g(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}g}"


def _p(value) -> str:
    if value is None:
        return "-"
    return "< 0.0001" if value <= 1e-4 else f"{value:.4g}"


def format_report(results: PilotResults) -> str:
    """The report as text (what ``socnav bench lab-study`` prints)."""
    c = results.config
    labels = [cond["label"] for cond in c.conditions]
    if c.human_planner == "tracked":
        lines = [f"Lab study (thesis ch. 6) analysis of tracked data ({c.protocol.get('source')}): "
                 f"{len(results.trials)} trials in {c.sessions} sessions, mean trial "
                 f"{c.duration:.1f} s", "Conditions: " + ", ".join(labels),
                 "Tracked data carry no goals: path irregularity is measured against each "
                 "segment's end point.", ""]
    else:
        lines = [f"Lab study (thesis ch. 6), simulated pilot: {c.sessions} sessions x "
                 f"{c.trials} trials of {c.duration:g} s, 3 simulated humans "
                 f"({c.human_planner.upper()}) per session, seed {c.seed}"
                 + (" (quick)" if c.quick else ""),
                 "Conditions: " + ", ".join(f"{cond['label']}={cond['planner']}"
                                            for cond in c.conditions)
                 + "  (TE=sf is a stand-in for the teleoperated robot)" * ("TE" in labels),
                 "The thesis compares real people; the point here is the pipeline and the "
                 "direction of effects.", ""]
    robot = sum(1 for s in results.segments if s.dataset == "robot")
    human = sum(1 for s in results.segments if s.dataset == "human")
    lines.append(f"Close-interaction segments (d < 1 m): robot {robot}, humans {human} "
                 f"(thesis: 1033 and 1566 over 105 trials; pilot over {len(results.trials)})")
    lines.append("")
    for dataset, (title, thesis) in _THESIS.items():
        lines.append(title)
        head = (f"  {'':4} | {'Sum Sq':>9} {'Mean Sq':>9} {'NumDF':>5} {'DenDF':>6} "
                f"{'F':>8} {'Pr(>F)':>9} | thesis: {'DenDF':>6} {'F':>7} {'Pr(>F)':>9} | "
                + " ".join(f"{lv:>14}" for lv in labels))
        lines.append(head)
        for model in results.models:
            if model.dataset != dataset:
                continue
            a = model.anova
            t = thesis.get(model.measure)
            means = " ".join(
                f"{_g(m.mean, 3):>6} ±{_g(None if m.mean is None else m.high - m.mean, 2):>6}"
                for m in model.means)
            thesis_cols = (f"{_g(t[3]):>6} {_g(t[4]):>7} {_p(t[5]):>9}" if t
                           else f"{'':>6} {'':>7} {'':>9}")
            lines.append(f"  {MEASURES[model.measure][0]:4} | {_g(a.sum_sq):>9} "
                         f"{_g(a.mean_sq):>9} {a.num_df:>5} {_g(a.den_df):>6} "
                         f"{_g(a.f_value):>8} {_p(a.p_value):>9} |         {thesis_cols} | "
                         f"{means}")
        used = {m.model for m in results.models if m.dataset == dataset}
        lines.append("  model: " + "; ".join(sorted(used)))
        lines.append("")
    lines.append("Expected means are the models' (± half the 95% CI), in each measure's unit: "
                 + ", ".join(f"{MEASURES[k][0]} {MEASURES[k][1]}" for k in MEASURES))
    lines.append("DenDF: containment rule: trials - sessions - 2 where the trial variance is "
                 "estimated non-zero, else N - sessions - 2 (the thesis' lmerTest used "
                 "Satterthwaite's).")
    lines.append("")
    lines.append("Directions of effects (thesis §6.3) against the pilot's expected means:")
    for d in results.directions:
        mark = "agrees" if d.agrees else "differs"
        sig = "significant" if d.significant else "not significant"
        lines.append(f"  {d.text:58} pilot {d.which}: {d.pilot or '-':3} -> {mark} "
                     f"(condition effect {sig})")
    agree = sum(d.agrees for d in results.directions)
    lines.append(f"  {agree} of {len(results.directions)} directions agree")
    lines.append("")
    lines.append("The robot's community metrics per trial (Francis et al.), means per condition:")
    names = ("robot_collisions", "robot_min_distance_to_person",
             "robot_personal_space_violation", "robot_min_time_to_collision",
             "robot_jerk_avg", "robot_velocity_avg", "gongs", "rule_breaks")
    lines.append(f"  {'':32} " + " ".join(f"{lv:>9}" for lv in labels))
    for name in names:
        lines.append(f"  {name:32} " + " ".join(
            f"{_g(results.robot_metrics[lv].get(name), 3):>9}" for lv in labels))
    lines.append("")
    lines.append(f"Likert questionnaire (Table 6.4): {c.likert}.")
    return "\n".join(lines)
