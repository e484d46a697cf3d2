"""Forced-choice judgements: the responses file, its tally and the proxy judge.

Responses file (CSV, UTF-8, one header row, one row per judgement):

=============  ==============================================================================
column         meaning
=============  ==============================================================================
study          study id (free text, non-empty)
trial          trial id within the study (non-empty)
rater          rater id; automatic judges use ``proxy:<basis>``, e.g. ``proxy:E-metrics``
method_left    method shown on the left
method_right   method shown on the right
choice         ``left`` | ``right`` | ``equal`` (the side judged better, or no preference)
catch          empty for a real trial, else the catch kind: ``identical`` (the same
               reconstruction on both sides; the right answer is ``equal``), ``broken-left`` /
               ``broken-right`` (that side is visibly broken; the right answer is the other side)
time_ms        milliseconds the rater took (non-negative integer; may be empty)
automatic      ``true`` for a proxy judge, ``false`` for a person
timestamp      ISO 8601 time of the judgement
=============  ==============================================================================

Scoring (DESIGN.md §5). A comparison is method A (the reference, "ours") against B. A win is
a judgement for A's side, a loss one for B's side, a tie ``equal``. Score = 100 (wins +
ties/2) / n, so 50 means no preference. The 95 % interval is Wilson's score interval applied
to that proportion, ties counted as half a win (n stays the number of judgements). The sign
test drops ties and is the exact two-sided binomial test of wins among wins + losses against
1/2. Position bias is the share of ``left`` among non-tie answers (0.5 = none).

Catch trials never enter scores. Exclusion rule: a rater who fails more than
``max_catch_failure`` (default 0.25) of the catch trials they answered is excluded entirely;
raters who answered no catch trial are kept. Automatic judges are tallied separately from
people (one row per judge id) and labelled "(automatic)".
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from recon.errors import ReconError

COLUMNS = ("study", "trial", "rater", "method_left", "method_right", "choice", "catch",
           "time_ms", "automatic", "timestamp")
CHOICES = ("left", "right", "equal")
CATCH_KINDS = ("identical", "broken-left", "broken-right")
DEFAULT_MAX_CATCH_FAILURE = 0.25
Z95 = 1.959963984540054  # standard normal quantile at 0.975


@dataclass(frozen=True)
class Response:
    """One judgement: one row of the responses file."""

    study: str
    trial: str
    rater: str
    method_left: str
    method_right: str
    choice: str
    catch: str = ""
    time_ms: int | None = None
    automatic: bool = False
    timestamp: str = ""

    def catch_passed(self) -> bool:
        """Whether a catch trial was answered right (identical -> equal, broken -> other side)."""
        right = {"identical": "equal", "broken-left": "right", "broken-right": "left"}
        return self.choice == right[self.catch]


@dataclass(frozen=True)
class RowProblem:
    """A malformed row that was skipped: its line number in the file and what is wrong."""

    line: int
    message: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.message}"


@dataclass(frozen=True)
class ResponsesFile:
    """The valid rows of a responses file and the skipped, malformed ones."""

    path: Path
    responses: tuple[Response, ...]
    problems: tuple[RowProblem, ...]


def responses_csv(responses: Iterable[Response]) -> str:
    """The text of a responses file holding ``responses``."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for r in responses:
        writer.writerow([r.study, r.trial, r.rater, r.method_left, r.method_right, r.choice,
                         r.catch, "" if r.time_ms is None else r.time_ms,
                         "true" if r.automatic else "false", r.timestamp])
    return buffer.getvalue()


def write_responses(responses: Iterable[Response], path: str | Path) -> Path:
    """Write ``responses`` as a responses CSV (atomically replaced)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(responses_csv(responses), encoding="utf-8")
    tmp.replace(path)
    return path


def read_responses(path: str | Path) -> ResponsesFile:
    """Read a responses CSV. Malformed rows are skipped and reported with their line number;
    a missing file or header raises :class:`ReconError`."""
    path = Path(path)
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected a responses CSV")
    with path.open(newline="", encoding="utf-8", errors="replace") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        missing = [c for c in COLUMNS if header is None or c not in header]
        if missing:
            raise ReconError(f"{path}: header row {header!r} lacks columns {missing}; "
                             f"expected the columns {list(COLUMNS)}")
        index = {name: header.index(name) for name in COLUMNS}
        good, problems, seen = [], [], set()
        line = reader.line_num
        for row in reader:
            start, line = line + 1, reader.line_num
            if not row:
                continue
            if len(row) != len(header):
                problems.append(RowProblem(start, f"{len(row)} fields; expected {len(header)}"))
                continue
            try:
                response = _parse_row({name: row[i].strip() for name, i in index.items()})
            except ValueError as err:
                problems.append(RowProblem(start, str(err)))
                continue
            key = (response.study, response.trial, response.rater)
            if key in seen:
                problems.append(RowProblem(start, f"duplicate judgement of trial "
                                           f"'{response.trial}' by rater '{response.rater}'"))
                continue
            seen.add(key)
            good.append(response)
    return ResponsesFile(path, tuple(good), tuple(problems))


def _parse_row(cells: dict[str, str]) -> Response:
    for name in ("study", "trial", "rater", "method_left", "method_right"):
        if not cells[name]:
            raise ValueError(f"field '{name}' is empty; expected a non-empty string")
    if cells["choice"] not in CHOICES:
        raise ValueError(f"field 'choice' is {cells['choice']!r}; expected one of {CHOICES}")
    if cells["catch"] and cells["catch"] not in CATCH_KINDS:
        raise ValueError(f"field 'catch' is {cells['catch']!r}; expected empty or one of "
                         f"{CATCH_KINDS}")
    if not cells["catch"] and cells["method_left"] == cells["method_right"]:
        raise ValueError(f"method_left and method_right are both {cells['method_left']!r} "
                         "in a real trial; expected two different methods")
    time_ms = None
    if cells["time_ms"]:
        if not cells["time_ms"].isdigit():
            raise ValueError(f"field 'time_ms' is {cells['time_ms']!r}; expected a "
                             "non-negative integer or empty")
        time_ms = int(cells["time_ms"])
    automatic = cells["automatic"].lower()
    if automatic not in ("true", "false"):
        raise ValueError(f"field 'automatic' is {cells['automatic']!r}; expected true or false")
    if cells["timestamp"]:
        try:
            datetime.fromisoformat(cells["timestamp"])
        except ValueError:
            raise ValueError(f"field 'timestamp' is {cells['timestamp']!r}; expected an "
                             "ISO 8601 time") from None
    return Response(cells["study"], cells["trial"], cells["rater"], cells["method_left"],
                    cells["method_right"], cells["choice"], cells["catch"], time_ms,
                    automatic == "true", cells["timestamp"])


# ---------------------------------------------------------------------------- statistics


def wilson_interval(successes: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of the proportion ``successes / n`` (successes may be
    fractional: ties count as half). Returns (low, high) in [0, 1]; (0, 1) when n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def sign_test(wins: int, losses: int) -> float:
    """Exact two-sided sign test: P-value of ``wins`` among ``wins + losses`` under p = 1/2
    (ties already dropped). 1.0 when there is nothing to test."""
    m = wins + losses
    if m == 0:
        return 1.0
    tail = sum(math.comb(m, i) for i in range(min(wins, losses) + 1))
    return min(1.0, 2 * tail / 2**m)


@dataclass(frozen=True)
class Comparison:
    """Tally of method A (the reference) against method B by one judge group."""

    method_a: str
    method_b: str
    judge: str  # "people", or the automatic judge's rater id
    automatic: bool
    raters: int
    wins: int
    ties: int
    losses: int
    left: int  # answers "left" among non-tie answers
    score: float  # 100 (wins + ties/2) / n
    ci_low: float  # Wilson 95 %, percent
    ci_high: float
    sign_p: float

    @property
    def n(self) -> int:
        return self.wins + self.ties + self.losses

    @property
    def left_share(self) -> float:
        sided = self.wins + self.losses
        return self.left / sided if sided else float("nan")


@dataclass(frozen=True)
class RaterCatch:
    """One rater's catch-trial record."""

    rater: str
    answered: int
    failed: int
    excluded: bool


@dataclass(frozen=True)
class Tally:
    comparisons: tuple[Comparison, ...]
    raters: tuple[RaterCatch, ...]
    max_catch_failure: float

    def rule(self) -> str:
        """The exclusion rule as applied, in words."""
        out = [r.rater for r in self.raters if r.excluded]
        tested = [r for r in self.raters if r.answered]
        text = (f"Catch trials are not scored. Raters failing more than "
                f"{100 * self.max_catch_failure:g} % of their catch trials are excluded: "
                f"{len(out)} of {len(self.raters)} raters excluded")
        text += f" ({', '.join(out)})." if out else "."
        failed = sum(r.failed for r in tested)
        answered = sum(r.answered for r in tested)
        return text + f" Catch answers failed overall: {failed} of {answered}."


def tally(responses: Iterable[Response], reference: str | None = None,
          max_catch_failure: float = DEFAULT_MAX_CATCH_FAILURE) -> Tally:
    """Tally judgements per comparison (A = ``reference`` where it is one of the pair, else
    the alphabetically first method) and per judge group, after the catch-trial exclusion."""
    responses = list(responses)
    catches: dict[str, list[bool]] = {}
    for r in responses:
        catches.setdefault(r.rater, [])
        if r.catch:
            catches[r.rater].append(r.catch_passed())
    raters = tuple(RaterCatch(rater, len(c), c.count(False),
                              bool(c) and c.count(False) / len(c) > max_catch_failure)
                   for rater, c in sorted(catches.items()))
    excluded = {r.rater for r in raters if r.excluded}
    groups: dict[tuple[str, str, str], list[Response]] = {}
    for r in responses:
        if r.catch or r.rater in excluded:
            continue
        pair = sorted((r.method_left, r.method_right))
        if reference in pair:
            pair = [reference, pair[1] if pair[0] == reference else pair[0]]
        judge = r.rater if r.automatic else "people"
        groups.setdefault((pair[0], pair[1], judge), []).append(r)
    comparisons = [_compare(a, b, judge, rows) for (a, b, judge), rows in sorted(groups.items())]
    return Tally(tuple(comparisons), raters, max_catch_failure)


def _compare(a: str, b: str, judge: str, rows: list[Response]) -> Comparison:
    wins = ties = losses = left = 0
    for r in rows:
        if r.choice == "equal":
            ties += 1
            continue
        left += r.choice == "left"
        chosen = r.method_left if r.choice == "left" else r.method_right
        wins += chosen == a
        losses += chosen != a
    n = wins + ties + losses
    low, high = wilson_interval(wins + ties / 2, n)
    return Comparison(a, b, judge, judge != "people", len({r.rater for r in rows}), wins, ties,
                      losses, left, 100 * (wins + ties / 2) / n, 100 * low, 100 * high,
                      sign_test(wins, losses))


def markdown_table(result: Tally, title: str | None = None) -> str:
    """Table 2/3 style markdown: one row per comparison and judge, with the rule stated."""
    lines = [f"### {title}", ""] if title else []
    lines += ["| A (reference) vs B | judge | raters | n | wins | ties | losses | score A (%) "
              "| 95 % CI (Wilson) | sign test p | left share |",
              "|---|---|---:|---:|---:|---:|---:|---:|---|---:|---:|"]
    for c in result.comparisons:
        judge = f"{c.judge} (automatic)" if c.automatic else c.judge
        left = "–" if math.isnan(c.left_share) else f"{c.left_share:.2f}"
        lines.append(f"| {c.method_a} vs {c.method_b} | {judge} | {c.raters} | {c.n} | {c.wins} "
                     f"| {c.ties} | {c.losses} | {c.score:.1f} | [{c.ci_low:.1f}, "
                     f"{c.ci_high:.1f}] | {c.sign_p:.3g} | {left} |")
    if not result.comparisons:
        lines.append("| (no scored judgements) | | | | | | | | | | |")
    lines += ["", "Score = 100 (wins + ties/2) / n; 50 = no preference. Wilson interval on that "
              "proportion with ties as half a win; sign test exact binomial, ties dropped; left "
              "share = share of 'left' among non-tie answers.", "", result.rule()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- proxy judge


@dataclass(frozen=True)
class ProxyTrial:
    """A trial for the proxy judge: the scene and which method is on which side."""

    study: str
    trial: str
    scene: str
    method_left: str
    method_right: str


def proxy_judge(trials: Iterable[ProxyTrial], metrics: Mapping[str, object],
                basis: str = "E-metrics", metric_names: Sequence[str] | None = None,
                tolerance: float = 1e-6) -> tuple[list[Response], list[str]]:
    """Judge trials automatically from per-scene metric tables (lower is better).

    ``metrics`` maps a method to a pandas DataFrame with columns ``scene, metric, value``.
    Per trial the judge averages, over the metrics both methods have finite values for (all
    of them, or ``metric_names``), each side's values; the lower mean wins, means within
    ``tolerance`` give ``equal``. Returns the responses (rater ``proxy:<basis>``, automatic)
    and one note per trial that could not be judged.
    """
    lookup = {m: _metric_lookup(m, table) for m, table in metrics.items()}
    stamp = datetime.now(UTC).isoformat(timespec="seconds")
    responses, skipped = [], []
    for t in trials:
        sides = []
        for method in (t.method_left, t.method_right):
            if method not in lookup:
                raise ReconError(f"proxy judge: no metrics table for method '{method}' "
                                 f"(have {sorted(lookup)})")
            sides.append(lookup[method].get(t.scene, {}))
        names = metric_names or sorted(set(sides[0]) | set(sides[1]))
        common = [n for n in names if np.isfinite(sides[0].get(n, np.nan))
                  and np.isfinite(sides[1].get(n, np.nan))]
        if not common:
            skipped.append(f"trial {t.trial} (scene {t.scene}): no metric with finite values "
                           "for both methods")
            continue
        left = float(np.mean([sides[0][n] for n in common]))
        right = float(np.mean([sides[1][n] for n in common]))
        choice = "equal" if abs(left - right) <= tolerance else ("left" if left < right
                                                                  else "right")
        responses.append(Response(t.study, t.trial, f"proxy:{basis}", t.method_left,
                                  t.method_right, choice, "", None, True, stamp))
    return responses, skipped


def _metric_lookup(method: str, table) -> dict[str, dict[str, float]]:
    cols = set(getattr(table, "columns", ()))
    if not {"scene", "metric", "value"} <= cols:
        raise ReconError(f"proxy judge: metrics table of '{method}' has columns "
                         f"{sorted(map(str, cols))}; expected scene, metric, value")
    out: dict[str, dict[str, float]] = {}
    for scene, metric, value in zip(table["scene"], table["metric"], table["value"],
                                    strict=True):
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ReconError(f"proxy judge: metrics table of '{method}', scene '{scene}', "
                             f"metric '{metric}': value {value!r}; expected a number") from None
        out.setdefault(str(scene), {})[str(metric)] = number
    return out

