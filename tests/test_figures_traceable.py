"""Every figure in README.md's results and benchmark tables comes from a committed results file.

The rule this test applies (kept here so that the README's authors can read it):

1. **Which tables.** Every Markdown table under the level-2 headings `## Results` (with its
   `###` subsections) and `## Benchmarks`, up to the next level-2 heading. Each of those
   sections must hold at least one table, so renaming a heading cannot make the check pass.
2. **Which cells.** Every body cell, except those of the descriptive columns: a column whose
   header is `what`, `task`, `metric`, `task / mode`, `command` or `target`. Targets
   (">= 0.95", "<= 600 s") are requirements, not measurements; commands and the descriptive
   columns hold settings (`--runs 20`, "64 arenas, 5 robots"). Every other column (expert,
   measured, ratio, wall, ...) is a measurement column, also any column added later.
3. **Which numbers.** In a measurement cell, after removing `code spans` (file names, field
   names), every decimal number: digits with optional thousands commas and an optional
   fraction (`417,785`, `2.39`, `0.6`); a range `0.6-1.3` is two numbers (`79-83 %`: both in
   %), a leading `-` after a space is a sign. Words carry no numbers (`pi_0` has none, "never" is not a figure). The
   unit written after the number (`%`, `ms`, `us`, `s`, `MB`) selects how it may be stored:
   `9 %` is 9 or the fraction 0.09, `2.3 ms` is 2.3 or 0.0023 s (or 2300 us), `2.39 us` is
   2.39 or 2.39e-6 s (or 0.00239 ms); a number without a unit is stored as written.
4. **Which sources.** The results files cited in the row's cells or in the table's preamble
   (the text between the table's heading and the table), as paths: `bench/results/*.json`,
   `recordings/baselines/*.json`, `recordings/experts/*/eval*.json`, or any `*metrics.json`.
   In a path, `<task>` stands for the row's task (first word of its `task` or `task / mode`
   cell); a path with any other `<placeholder>` names a scheme, not a file, and cites
   nothing. A cited file must exist, parse as JSON and be committed (tracked by git).
5. **The match.** A figure written with d decimals matches a number v of a cited file (any
   value, at any depth, of any of the row's sources) when |v * scale - figure| <= 0.5 * 10^-d
   for one of its unit's scales: the file's value rounded as the README rounds it. Booleans
   are not numbers.

A measurement cell with numbers but no source, a cited file that is missing, uncommitted or not
JSON, and a figure found in none of the row's sources are each reported with the table, row and
cell, and fail the test.
"""
from __future__ import annotations

import functools
import json
import math
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import pytest

ROOT = Path(__file__).resolve().parents[1]

SECTIONS = ("Results", "Benchmarks")
DESCRIPTIVE = {"what", "task", "metric", "task / mode", "command", "target"}
TASK_COLUMNS = ("task", "task / mode")
SOURCE_PATTERNS = (r"bench/results/[^/\s]+\.json", r"recordings/baselines/[^/\s]+\.json",
                   r"recordings/experts/[^/\s]+/eval[^/\s]*\.json", r"(?:[^\s]*/)?[^/\s]*metrics\.json")
PATH_RE = re.compile(r"[A-Za-z0-9_./<>*-]+\.json")
NUMBER_RE = re.compile(
    r"(?<![\w.])(?P<sign>(?<![\d)])-)?(?P<int>\d{1,3}(?:,\d{3})+|\d+)(?:\.(?P<frac>\d+))?(?![\w])"
    r"(?:\s*(?P<unit>%|ms|us|µs|MB|s)(?![\w/]))?")
SCALES = {None: (1.0,), "%": (1.0, 100.0), "ms": (1.0, 1e3, 1e-3), "us": (1.0, 1e6, 1e3),
          "µs": (1.0, 1e6, 1e3), "s": (1.0,), "MB": (1.0,)}


@dataclass
class Table:
    """One Markdown table: the section it is in, its preamble, header and body rows."""
    section: str
    preamble: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)


@dataclass(frozen=True)
class Figure:
    value: float
    decimals: int
    unit: str | None
    text: str


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def tables(markdown: str, sections: Iterable[str] = SECTIONS) -> dict[str, list[Table]]:
    """The tables of each wanted level-2 section, with the text above each since its heading."""
    found: dict[str, list[Table]] = {s: [] for s in sections}
    section: str | None = None
    preamble: list[str] = []
    lines = markdown.splitlines()
    i = 0
    in_code = False
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            in_code = not in_code
        if not in_code and line.startswith("## "):
            section = line[3:].strip()
            section = section if section in found else None
            preamble = []
        elif not in_code and line.startswith("### "):
            preamble = []
        elif (not in_code and section and line.lstrip().startswith("|") and i + 1 < len(lines)
              and re.fullmatch(r"\s*\|(\s*:?-{3,}:?\s*\|)+\s*", lines[i + 1])):
            table = Table(section, "\n".join(preamble), [h.lower() for h in _cells(line)])
            i += 2
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                table.rows.append(_cells(lines[i]))
                i += 1
            found[section].append(table)
            preamble = []
            continue
        else:
            preamble.append(line)
        i += 1
    return found


def figures(cell: str) -> list[Figure]:
    """The numbers of a measurement cell (rule 3)."""
    text = re.sub(r"`[^`]*`", " ", cell)
    found = list(NUMBER_RE.finditer(text))
    out = []
    for k, m in enumerate(found):
        frac = m.group("frac") or ""
        value = float(m.group("int").replace(",", "") + ("." + frac if frac else ""))
        if m.group("sign"):
            value = -value
        unit = m.group("unit")
        if unit is None and k + 1 < len(found) and text[m.end():found[k + 1].start()] == "-":
            unit = found[k + 1].group("unit")          # a range: "79-83 %" is 79 % to 83 %
        out.append(Figure(value, len(frac), unit, m.group(0).strip()))
    return out


def citations(text: str, task: str | None) -> list[str]:
    """The results-file paths cited in `text` (rule 4), `<task>` replaced by the row's task."""
    out = []
    for path in PATH_RE.findall(text):
        if "<task>" in path:
            if task is None:
                continue
            path = path.replace("<task>", task)
        if "<" in path or ">" in path or "*" in path:
            continue
        if any(re.fullmatch(p, path) for p in SOURCE_PATTERNS) and path not in out:
            out.append(path)
    return out


def json_numbers(data: Any) -> list[float]:
    """Every number of a parsed JSON document, at any depth (booleans excluded)."""
    if isinstance(data, bool) or data is None:
        return []
    if isinstance(data, (int, float)):
        return [float(data)] if math.isfinite(data) else []
    if isinstance(data, dict):
        return [x for v in data.values() for x in json_numbers(v)]
    if isinstance(data, list):
        return [x for v in data for x in json_numbers(v)]
    return []


def matches(fig: Figure, numbers: Iterable[float]) -> bool:
    """Rule 5: some number, in one of the unit's scales, rounds to the figure as written."""
    tol = 0.5 * 10.0 ** -fig.decimals + 1e-9 * abs(fig.value)
    return any(abs(v * s - fig.value) <= tol for v in numbers for s in SCALES[fig.unit])


def git_tracked(root: Path) -> Callable[[str], bool] | None:
    """A predicate "is this path committed" for a git work tree, None outside one."""
    out = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], capture_output=True, text=True)
    if out.returncode != 0:
        return None
    files = set(out.stdout.split("\0"))
    return lambda path: path in files


def check(markdown: str, root: Path, tracked: Callable[[str], bool] | None) -> tuple[list[str], int]:
    """Problems of the README's figures (each naming table, row and cell), and figures checked."""
    problems: list[str] = []
    checked = 0
    cache: dict[str, list[float] | str] = {}

    def numbers(path: str) -> list[float] | str:
        if path not in cache:
            file = root / path
            if not file.is_file():
                cache[path] = "does not exist"
            elif tracked is not None and not tracked(path):
                cache[path] = "is not committed (git add it)"
            else:
                try:
                    cache[path] = json_numbers(json.loads(file.read_text()))
                except (OSError, ValueError) as exc:
                    cache[path] = f"is not readable JSON ({exc})"
        return cache[path]

    for section, found in tables(markdown).items():
        if not found:
            problems.append(f"section '## {section}': no table found (the check needs its tables)")
        for t_index, table in enumerate(found):
            where_t = f"'## {section}' table {t_index + 1} ({' | '.join(table.header)})"
            task_col = next((table.header.index(c) for c in TASK_COLUMNS if c in table.header), None)
            for r_index, row in enumerate(table.rows):
                where_r = f"row {r_index + 1} '{row[0]}'"
                task = row[task_col].split()[0] if task_col is not None and row[task_col] else None
                sources = citations(table.preamble, task)
                for cell in row:
                    sources += [c for c in citations(cell, task) if c not in sources]
                pool: list[float] = []
                broken = False
                for src in sources:
                    got = numbers(src)
                    if isinstance(got, str):
                        problems.append(f"{where_t}, {where_r}: cited file {src} {got}")
                        broken = True     # its figures are not looked up: the file is the problem
                    else:
                        pool += got
                for col, cell in enumerate(row):
                    name = table.header[col] if col < len(table.header) else f"column {col + 1}"
                    if name in DESCRIPTIVE:
                        continue
                    figs = figures(cell)
                    checked += len(figs)
                    if figs and not sources:
                        problems.append(f"{where_t}, {where_r}, column '{name}': figures "
                                        f"{[f.text for f in figs]} cite no results file")
                        continue
                    for fig in [] if broken else figs:
                        if not matches(fig, pool):
                            problems.append(f"{where_t}, {where_r}, column '{name}': {fig.text!r} "
                                            f"occurs in none of {sources}")
    return problems, checked


# ---------------------------------------------------------------------------------- the README

README = (ROOT / "README.md").read_text()


@functools.lru_cache(maxsize=1)
def _readme_problems() -> tuple[tuple[str, ...], int]:
    problems, checked = check(README, ROOT, git_tracked(ROOT))
    return tuple(problems), checked


def _row_ids() -> list[str]:
    """One test per table row ("Results 2 row 1: searching / segmented"), so a failure names it."""
    return [f"{section} {t + 1} row {r + 1}: {row[0][:50]}" for section, found in tables(README).items()
            for t, table in enumerate(found) for r, row in enumerate(table.rows)]


def test_readme_has_the_tables_and_their_figures() -> None:
    problems, checked = _readme_problems()
    assert not [p for p in problems if p.startswith("section")], problems
    assert checked >= 40, f"only {checked} figures found: did the tables move?"


@pytest.mark.parametrize("row", _row_ids())
def test_readme_row_figures_are_in_their_cited_results_files(row: str) -> None:
    section, t, _, r = row.split(":", 1)[0].split(" ")
    mine = [p for p in _readme_problems()[0] if p.startswith(f"'## {section}' table {t} (") and f", row {r} '" in p]
    assert not mine, "figures without a source:\n" + "\n".join(mine)


# ------------------------------------------------------------- the checker on synthetic READMEs

SYNTHETIC = """# demo

## Usage

| task | command |
| --- | --- |
| anything | `run --steps 99` |

## Results

Scores from `recordings/baselines/<task>_random.json`.

| task | metric | random policy | target |
| --- | --- | --- | --- |
| navigation | fraction in P | 0.01 / 0.00 (9 % reach), {nav} | >= 0.95 |

## Benchmarks

| what | command | measured | target |
| --- | --- | --- | --- |
| simulator, 64 arenas | `python bench/bench_sim.py` | {sim} | >= 250,000 |
"""

GOOD = dict(nav="17.5 s", sim="417,785 robot-steps/s, 2.39 us, load 0.6-1.3 (`bench/results/sim-x.json`)")


@pytest.fixture
def project(tmp_path: Path) -> Path:
    (tmp_path / "recordings" / "baselines").mkdir(parents=True)
    (tmp_path / "bench" / "results").mkdir(parents=True)
    (tmp_path / "recordings" / "baselines" / "navigation_random.json").write_text(json.dumps(
        {"summary": {"fraction_in_goal_at_end": 0.0104, "fraction_in_goal_at_end_min": 0.0,
                     "fraction_reached": 0.09, "time_to_first_reach_s_mean": 17.514, "done": True}}))
    (tmp_path / "bench" / "results" / "sim-x.json").write_text(json.dumps(
        {"rate": 417785.3, "us_per_robot_step": 2.3935e-6,
         "run": {"load_average_start": [0.61, 0.5, 0.4], "load_average_end": [1.27, 0.9, 0.7]}}))
    return tmp_path


def _check(project: Path, tracked=None, **cells) -> list[str]:
    problems, _ = check(SYNTHETIC.format(**{**GOOD, **cells}), project, tracked)
    return problems


def test_synthetic_readme_with_every_figure_sourced_passes(project: Path) -> None:
    problems, checked = check(SYNTHETIC.format(**GOOD), project, None)
    assert problems == []
    # 0.01, 0.00, 9 %, 17.5 s / 417,785, 2.39 us, 0.6, 1.3; targets, commands and "64 arenas" not
    assert checked == 8


@pytest.mark.parametrize("cells, expected", [
    (dict(nav="17.6 s"), r"'17.6 s' occurs in none of \['recordings/baselines/navigation_random.json'\]"),
    (dict(sim="417,786 robot-steps/s (`bench/results/sim-x.json`)"), r"'417,786' occurs in none"),
    (dict(sim="load 0.2-1.3 (`bench/results/sim-x.json`)"), r"'0.2' occurs in none"),
    (dict(sim="2.4 ms (`bench/results/sim-x.json`)"), r"'2.4 ms' occurs in none"),
    (dict(sim="417,785 robot-steps/s at load 0.6-1.3"), r"figures \['417,785', '0.6', '1.3'\] cite no results file"),
    (dict(sim="417,785 (`bench/results/sim-y.json`)"), r"cited file bench/results/sim-y.json does not exist"),
    (dict(sim="417,785 (`bench/results/<bench>-<date>.json`)"), r"cite no results file"),
])
def test_a_figure_without_a_source_fails(project: Path, cells: dict, expected: str) -> None:
    problems = _check(project, **cells)
    assert len(problems) == 1 and re.search(expected, problems[0]), problems


def test_task_placeholder_takes_the_rows_task(project: Path) -> None:
    text = SYNTHETIC.format(**GOOD).replace("| navigation | fraction", "| searching | fraction")
    problems, _ = check(text, project, None)
    assert any("recordings/baselines/searching_random.json does not exist" in p for p in problems)


def test_uncommitted_or_unreadable_sources_fail(project: Path) -> None:
    problems = _check(project, tracked=lambda p: p != "bench/results/sim-x.json")
    assert len(problems) == 1 and "sim-x.json is not committed" in problems[0]
    (project / "bench" / "results" / "sim-x.json").write_text("{broken")
    problems = _check(project)
    assert len(problems) == 1 and "sim-x.json is not readable JSON" in problems[0]


def test_units_scale_only_as_their_unit_allows(project: Path) -> None:
    # 9 % may be the fraction 0.09; a bare 9 may not, nor 0.09 as "9 s"
    assert _check(project) == []
    problems = _check(project, nav="9 (`recordings/baselines/navigation_random.json`)")
    assert len(problems) == 1 and "'9' occurs in none" in problems[0]
    problems = _check(project, nav="9 s")
    assert len(problems) == 1 and "'9 s' occurs in none" in problems[0]


def test_a_results_section_without_tables_fails(project: Path) -> None:
    text = SYNTHETIC.format(**GOOD).replace("## Benchmarks", "## Speed")
    problems, _ = check(text, project, None)
    assert problems == ["section '## Benchmarks': no table found (the check needs its tables)"]


def test_number_parsing() -> None:
    got = [(f.value, f.decimals, f.unit) for f in figures(
        "pi_0: 10.0; 1,001,600 steps, 0.6-1.3, 9 %, 2.3 ms, R_omega_2 -0.5 `--runs 20` 3-7 ms")]
    assert got == [(10.0, 1, None), (1001600.0, 0, None), (0.6, 1, None), (1.3, 1, None),
                   (9.0, 0, "%"), (2.3, 1, "ms"), (-0.5, 1, None), (3.0, 0, "ms"), (7.0, 0, "ms")]
