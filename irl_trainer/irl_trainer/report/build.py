"""build_report: run directories (metrics.json, reward weights, bags) -> report.md + PNGs + HTML.

One section per setting (task x mode): the per-round metrics table, the paper's figures for
the final round (Fig. 4/7 reward traces, Fig. 5/8 heat maps, Fig. 6 boxes over time for
searching, Fig. 9 paths for navigation), a rounds-progress figure, the transfer table when the run has a transfer.json
(report/transfer.py), configuration and versions.
"""
from __future__ import annotations

import logging
import platform
import re
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Sequence

import numpy as np
from policy_node.reward_arch import DEFAULT_ARCH

from epuck_sim.tasks import get_task

from . import document as doc
from . import figures, series
from .episodes import Episode, read_episodes, read_many
from .runs import ReportError, Run, find_runs
from .transfer import transfer_blocks

if TYPE_CHECKING:
    from ..reward_net import TanhMLPRewardNet

log = logging.getLogger("swarm_irl.report")

REPORT_MD = "report.md"
REPORT_HTML = "report.html"


def build_report(run_dir_or_dirs: str | Path | Iterable[str | Path], out_dir: str | Path,
                 heat_bins: int = 20, trace_episodes: int = 3, trace_robot: int = 0) -> Path:
    """Write report.md, report.html and the figures into out_dir; return report.md's path.

    run_dir_or_dirs: a run directory (holding metrics.json), a `reproduce` output root (one
    run per subdirectory), or several of either. Bad input raises ReportError naming the
    file and the field.
    """
    if heat_bins < 2:
        raise ValueError(f"heat_bins must be >= 2, got {heat_bins}")
    runs = find_runs(run_dir_or_dirs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    blocks: list[doc.Block] = [
        doc.Heading(1, "swarm-irl: IRL reproduction report"),
        doc.Paragraph(f"Deep inverse RL for E-puck swarms ({', '.join(sorted({r.task for r in runs}))}). Each "
                      "section is one setting (task x feature mode); figures show the final "
                      "round, the table every round. Regenerate with "
                      "`python -m irl_trainer.report <run dir>`."),
        _overview(runs),
    ]
    for run in runs:
        log.info("section %s from %s", run.name, run.directory)
        blocks += _section(run, out, heat_bins, trace_episodes, trace_robot)
    blocks += _software(runs)
    md_path = out / REPORT_MD
    md_path.write_text(doc.to_markdown(blocks))
    (out / REPORT_HTML).write_text(doc.to_html(blocks, "swarm-irl IRL report"))
    return md_path


def _overview(runs: Sequence[Run]) -> doc.Table:
    """One row per setting: the final round's headline numbers."""
    rows = []
    for run in runs:
        last = run.final_record
        metric = last["task_metric"]
        rr = last["reward_recovery"]
        rows.append([run.task, run.mode, metric, doc.fmt(last["expert_scores"][metric]),
                     doc.fmt(last["policy_scores"][metric]), doc.fmt(last["task_metric_ratio"]),
                     doc.fmt(rr["pearson"]), doc.fmt(rr["epic"]), str(run.directory)])
    return doc.Table(["task", "mode", "task metric", "expert", "IRL (returned round)", "ratio",
                      "Pearson", "EPIC", "run directory"], rows)


def _selection_text(run: Run) -> str:
    """How the returned round was chosen (empty for runs without round_selection)."""
    sel = run.metrics.get("round_selection") or {}
    if not sel.get("distances"):
        return ""
    if sel.get("method") == "last":
        return " (the last round)"
    dist = ", ".join(f"{d:.3f}" for d in sel["distances"])
    return (f" (selected: smallest state-match distance to the expert's states, per round "
            f"{dist})")


def rounds_table(run: Run) -> doc.Table:
    """One row per round: task metrics of expert and IRL policy, ratios, recovery, accuracy."""
    rows = []
    for rec in run.rounds:
        metric = rec["task_metric"]
        rr = rec["reward_recovery"]
        rows.append([str(rec["round"]), doc.fmt(rec["expert_scores"][metric]),
                     doc.fmt(rec["policy_scores"][metric]), doc.fmt(rec["task_metric_ratio"]),
                     doc.fmt(rec["expert_scores"].get("true_return")),
                     doc.fmt(rec["policy_scores"].get("true_return")),
                     doc.fmt(rec["true_return_ratio"]), doc.fmt(rr["pearson"]),
                     doc.fmt(rr["spearman"]), doc.fmt(rr["epic"]),
                     doc.fmt(rec["discriminator_accuracy"])])
    metric = run.rounds[0]["task_metric"]
    return doc.Table(["round k", f"expert {metric}", f"IRL pi_k {metric}", "ratio",
                      "expert true return", "IRL true return", "return ratio",
                      "Pearson", "Spearman", "EPIC", "disc. accuracy"], rows)


def _section(run: Run, out: Path, heat_bins: int, trace_episodes: int,
             trace_robot: int) -> list[doc.Block]:
    from ..reward_net import load_reward_net

    k = run.final_round
    reward_path = run.reward_path(k)
    net, meta = load_reward_net(reward_path)
    for key in ("task", "mode"):
        if meta.get(key) != getattr(run, key):
            raise ReportError(f"{reward_path}: reward network {key} is {meta.get(key)!r}, "
                              f"but {run.metrics_path} says {getattr(run, key)!r}")
    # runs from before the reward_net field all used the paper's network
    configured = run.metrics["config"].get("recipe", {}).get("reward_net", DEFAULT_ARCH)
    if net.arch.name != configured:
        raise ReportError(f"{reward_path}: reward network architecture is {net.arch.name!r}, "
                          f"but {run.metrics_path} says {configured!r}")
    expert = _complete_first(read_many(run.expert_bags(), run.task))
    learner = _complete_first(read_episodes(run.learner_bag(k), run.task))
    goal_radius = float(learner[0].description["goal"]["radius"])
    true_fn = series.true_reward_fn(run.task, goal_radius)
    learned_fn = series.learned_reward_fn(net, run.mode)
    label = f"{run.task}, {run.mode} mode"
    spec = get_task(run.task)
    nums = spec.paper_figures
    blocks: list[doc.Block] = [
        doc.Heading(2, f"{run.task} / {run.mode}"),
        doc.Paragraph(f"Run `{run.directory}`: {len(run.rounds)} round(s); the IRL policy is "
                      f"pi_{k}, trained on R_omega_{k}{_selection_text(run)}. Expert: {len(expert)} episode(s) from "
                      f"{len(run.expert_bags())} bag(s); IRL swarm: {len(learner)} episode(s) "
                      f"of pi_{k} from `{run.learner_bag(k).name}`."),
        doc.Heading(3, "Metrics per round"),
        doc.Paragraph(f"Task metric: {spec.metric_label} ({spec.metric}). Ratios are IRL / expert. "
                      "Pearson, Spearman and EPIC compare R_omega_k with the true reward on "
                      "the coverage mix of expert, learner and random transitions (EPIC 0 = "
                      "same reward up to shaping and scale). Discriminator accuracy is the "
                      "balanced accuracy of sigmoid(R_omega_k) > 0.5 on expert vs pi_k states "
                      "(0.5 = indistinguishable)."),
        rounds_table(run),
    ]
    blocks += reward_net_blocks(net, run.task, reward_path)
    blocks += _trace_block(run, out, learner, true_fn, learned_fn, trace_episodes, trace_robot,
                           _fig(nums, "trace", "reward trace"), label, k)
    blocks += _heat_block(run, out, expert, learner, true_fn, learned_fn, heat_bins,
                          _fig(nums, "heat", "reward heat map"), label, k)
    if "boxes" in spec.report_figures:
        blocks += _boxes_block(run, out, expert, learner, _fig(nums, "boxes", "boxes over time"), label, k)
    if "goal" in spec.report_figures:
        blocks += _goal_block(run, out, expert, learner, label, k)
    if "paths" in spec.report_figures:
        blocks += _paths_block(run, out, expert, learner, _fig(nums, "paths", "paths"), label, k)
    blocks += _rounds_block(run, out, label)
    blocks += transfer_blocks(run.directory)      # only when the run has a transfer.json
    blocks += _config_block(run)
    return blocks


def reward_net_blocks(net: "TanhMLPRewardNet", task: str, path: Path) -> list[doc.Block]:
    """The architecture of the returned reward network; a linear one's weights as a table
    (each says how much its feature is rewarded)."""
    blocks: list[doc.Block] = [
        doc.Heading(3, "Reward network"),
        doc.Paragraph(f"`{path.name}`: {net.arch.describe()}; {net.arch.summary}.")]
    if not net.arch.hidden:
        weights = net.feature_weights(task)
        blocks.append(doc.Table(["feature", "weight"], [[k, doc.fmt(v)] for k, v in weights.items()]))
    return blocks


def _complete_first(episodes: list[Episode]) -> list[Episode]:
    """Episodes that ran to their end first (stable), so single-episode figures show whole ones."""
    def complete(e: Episode) -> bool:
        return all(len(t.times_s) > int(e.description["episode_steps"]) for t in e.tracks)
    return sorted(episodes, key=lambda e: not complete(e))


def _fig(numbers: dict[str, int], kind: str, name: str) -> str:
    """A figure's label: the paper's number where the task has one ("Fig. 4"), else its name."""
    return f"Fig. {numbers[kind]}" if kind in numbers else name.capitalize()


def _file_prefix(label: str) -> str:
    """The file-name prefix of a figure label: "Fig. 4" -> "fig4_"; a figure without a paper
    number has none."""
    number = re.fullmatch(r"Fig\. (\d+)", label)
    return f"fig{number.group(1)}_" if number else ""


def _image(out: Path, path: Path, alt: str, caption: str) -> doc.Image:
    """An image block with its path relative to the report."""
    return doc.Image(str(path.relative_to(out)), alt, caption)


def _trace_block(run: Run, out: Path, learner: list[Episode], true_fn: series.RewardFn,
                 learned_fn: series.RewardFn, count: int, robot: int, fig: str, label: str,
                 k: int) -> list[doc.Block]:
    """Fig. 4 / 7 and its caption."""
    tr = series.reward_trace(run.task, learner, true_fn, learned_fn, robot=robot, count=count)
    path = figures.reward_trace_figure(
        out / f"{run.name}_{_file_prefix(fig)}reward_trace.png", tr.times_s, series.minmax(tr.true),
        series.minmax(tr.learned), tr.boundaries_s,
        f"{fig}: normalised IRL reward $R_{{\\omega_{k}}}$ and true reward ({label})\n"
        f"IRL swarm $\\pi_{k}$, robot {tr.robot}, {len(tr.episodes)} episode(s)")
    r = float(np.corrcoef(tr.true, tr.learned)[0, 1]) if len(tr.true) > 1 and \
        np.std(tr.true) > 0 and np.std(tr.learned) > 0 else float("nan")
    cap = (f"How to read: per-step rewards of robot {tr.robot} along {len(tr.episodes)} "
           f"recorded episode(s) of the IRL policy pi_{k} (episodes {tr.episodes}); each curve "
           f"is min-max normalised over the shown window, dashed lines mark episode starts. "
           f"Curves that rise and fall together mean R_omega rewards the same moments as the "
           f"hand-made reward. Pearson r of the raw per-step rewards here: {doc.fmt(r)}.")
    return [doc.Heading(3, f"{fig}: reward over time"), _image(out, path, f"{fig}", cap)]


def _heat_block(run: Run, out: Path, expert: list[Episode], learner: list[Episode],
                true_fn: series.RewardFn, learned_fn: series.RewardFn, bins: int, fig: str,
                label: str, k: int) -> list[doc.Block]:
    """Fig. 5 / 8 over expert + final-learner transitions, and its caption."""
    rows = np.concatenate([series.episode_rows(run.task, expert),
                           series.episode_rows(run.task, learner)])
    grid = series.heat_grid(run.task, rows, true_fn, learned_fn, bins)
    spec = get_task(run.task)
    (xl, _, _), (yl, _, _) = spec.heat_axes
    angle = spec.heat_angle_y
    path = figures.heatmap_figure(
        out / f"{run.name}_{_file_prefix(fig)}heatmap.png", grid.x_edges, grid.y_edges, grid.learned,
        grid.true, xl, yl, f"{fig}: recovered $R_{{\\omega_{k}}}$ (left) vs true reward "
        f"(right), expert + IRL states ({label})", angle_y=angle)
    rr = run.final_record["reward_recovery"]
    cap = (f"How to read: each cell is the mean reward of the transitions whose arriving (t) "
           f"values fall in it (the rewards also depend on the t-1 values, which are averaged "
           f"over); {grid.transitions} transitions of the expert and the IRL swarm, "
           f"{bins} x {bins} cells, grey = no data. Similar colour patterns mean the recovered "
           f"reward ranks states like the true one. Pearson r over the non-empty cells: "
           f"{doc.fmt(grid.cell_pearson)}; over the coverage mix (metrics.json): Pearson "
           f"{doc.fmt(rr['pearson'])}, Spearman {doc.fmt(rr['spearman'])}, EPIC "
           f"{doc.fmt(rr['epic'])}.")
    return [doc.Heading(3, f"{fig}: reward heat maps"), _image(out, path, f"{fig}", cap)]


def _boxes_block(run: Run, out: Path, expert: list[Episode], learner: list[Episode], fig: str,
                 label: str, k: int) -> list[doc.Block]:
    """Fig. 6 and its caption."""
    e_times, l_times = series.box_times(expert), series.box_times(learner)
    duration = max(e.duration_s for e in [*expert, *learner])
    boxes = max(len(e.description["boxes"]) for e in [*expert, *learner])
    path = figures.boxes_figure(out / f"{run.name}_{_file_prefix(fig)}boxes.png", e_times, l_times,
                                duration, boxes,
                                f"{fig}: boxes collected over time, expert vs IRL swarm "
                                f"$\\pi_{k}$ ({label})")
    mean_e = np.mean([len(t) for t in e_times]) if e_times else float("nan")
    mean_l = np.mean([len(t) for t in l_times]) if l_times else float("nan")
    cap = (f"How to read: left, boxes found so far against time in each recorded episode "
           f"(thin) and the mean (thick); right, the mean time at which the k-th box was found. "
           f"Times come from the task flags and header stamps in the bags. Boxes per episode: "
           f"expert {doc.fmt(float(mean_e), 2)} ({len(e_times)} episodes), IRL "
           f"{doc.fmt(float(mean_l), 2)} ({len(l_times)} episodes, {_collected_where(run)}, "
           f"with exploration noise).")
    return [doc.Heading(3, f"{fig}: boxes collected over time"),
            _image(out, path, f"{fig}", cap)]


def _goal_block(run: Run, out: Path, expert: list[Episode], learner: list[Episode], label: str,
                k: int) -> list[doc.Block]:
    """Robots inside P over time (navigation) and its caption."""
    duration = max(e.duration_s for e in [*expert, *learner])
    grid = np.linspace(0.0, duration, 400)
    e_frac, l_frac = series.inside_fraction(expert, grid), series.inside_fraction(learner, grid)
    path = figures.goal_figure(out / f"{run.name}_goal_over_time.png", grid, e_frac, l_frac,
                               f"Robots inside the goal area P over time, expert vs IRL swarm "
                               f"$\\pi_{k}$ ({label})")
    cap = ("How to read: the share of the swarm whose task flag (inside P) is set, against "
           "time, for each recorded episode (thin) and the mean (thick); the navigation "
           "counterpart of Fig. 6, from the same flags and stamps. End-of-episode values: "
           f"expert {doc.fmt(float(np.mean([f[-1] for f in e_frac])), 2)}, IRL "
           f"{doc.fmt(float(np.mean([f[-1] for f in l_frac])), 2)}.")
    return [doc.Heading(3, "Robots inside P over time"), _image(out, path, "inside P", cap)]


def _render_paths(episode: Episode) -> np.ndarray:
    """The arena of an episode with every robot's trail, drawn by epuck_sim.render."""
    from epuck_sim.render import frame_from_description, render_frame

    p = series.episode_paths(episode)
    frame = frame_from_description(episode.description, p.final_poses, step=p.last_step,
                                   flags=p.final_flags, trails=p.trails)
    return render_frame(frame, show_sensors=False, width_px=720)


def _paths_block(run: Run, out: Path, expert: list[Episode], learner: list[Episode], fig: str,
                 label: str, k: int) -> list[doc.Block]:
    """Fig. 9: first complete expert and IRL episodes, and the caption."""
    e, lr = expert[0], learner[0]
    path = figures.paths_figure(out / f"{run.name}_{_file_prefix(fig)}paths.png", _render_paths(e),
                                _render_paths(lr), f"expert swarm (bag {e.bag.name}, episode {e.index})",
                                f"IRL swarm $\\pi_{k}$ (bag {lr.bag.name}, episode {lr.index})",
                                f"{fig}: paths, expert vs IRL swarm ({label})")
    cap = ("How to read: each line is one robot's path over a whole recorded episode "
           "(circle = start, disc with arrow = final pose and heading, green ring = inside P). "
           "Paths converging on the yellow goal area P in both panels mean the IRL swarm "
           "reaches the goal like the expert, not necessarily by the same routes.")
    return [doc.Heading(3, f"{fig}: paths"), _image(out, path, f"{fig}", cap)]


def _rounds_block(run: Run, out: Path, label: str) -> list[doc.Block]:
    """Progress over rounds and its caption."""
    recs = run.rounds
    path = figures.rounds_figure(
        out / f"{run.name}_rounds.png", [r["round"] for r in recs],
        [_num(r["task_metric_ratio"]) for r in recs], [_num(r["true_return_ratio"]) for r in recs],
        [r["reward_recovery"]["pearson"] for r in recs], [r["reward_recovery"]["epic"] for r in recs],
        f"Progress over IRL rounds ({label})", returned=run.final_round)
    cap = ("How to read: left, how close each round's policy comes to the expert (1 = expert "
           "level; the ringed point is the policy the run returns); right, how close each round's reward is to the true one (Pearson up and "
           "EPIC down is better). Values as in the table above.")
    return [doc.Heading(3, "Progress over rounds"), _image(out, path, "rounds", cap)]


def _num(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _collected_where(run: Run) -> str:
    """Where the learner's states came from: the simulator or the live graph."""
    kind = (run.metrics.get("collector") or {}).get("kind", "sim")
    return "recorded on the live graph" if kind == "live" else "simulated"


def _config_block(run: Run) -> list[doc.Block]:
    rows = [[k, doc.fmt(v)] for k, v in _flatten(run.metrics["config"])]
    m = run.metrics
    run_rows = [["status", str(m.get("status", "-"))],
                ["collector", ", ".join(f"{k}={v}" for k, v in (m.get("collector") or {}).items()) or "-"]]
    arena = m.get("arena") or {}
    for side in ("bags", "learner"):
        a = arena.get(side) or {}
        if a:
            run_rows.append([f"arena ({side})", ", ".join(
                f"{k}={doc.fmt(a[k])}" for k in ("num_robots", "goal_center", "goal_radius",
                                                  "num_boxes", "episode_steps") if k in a)])
    if arena:
        run_rows.append(["arena overrides", ", ".join(f"{k}={doc.fmt(v)}" for k, v in
                                                      (arena.get("overrides") or {}).items()) or "none"])
    timing = run.metrics.get("timing_s") or {}
    blocks: list[doc.Block] = [doc.Heading(3, "Run"), doc.Table(["", ""], run_rows),
                               doc.Heading(3, "Configuration"), doc.Table(["parameter", "value"], rows)]
    if timing:
        blocks += [doc.Paragraph("Wall time per phase of the run [s]:"),
                   doc.Table(["phase", "seconds"], [[k, doc.fmt(v, 1)] for k, v in timing.items()])]
    return blocks


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def _software(runs: Sequence[Run]) -> list[doc.Block]:
    names = sorted({n for r in runs for n in r.metrics["versions"]})
    header = ["package"] + [r.name for r in runs]
    rows = [[n] + [str(r.metrics["versions"].get(n, "-")) for r in runs] for n in names]
    here = {"python": platform.python_version()}
    for pkg in ("matplotlib", "numpy"):
        try:
            here[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            here[pkg] = "unknown"
    return [doc.Heading(2, "Software versions"),
            doc.Paragraph("Versions recorded by each run (metrics.json):"),
            doc.Table(header, rows),
            doc.Paragraph("Report generated with " + ", ".join(f"{k} {v}" for k, v in here.items())
                          + ".")]
