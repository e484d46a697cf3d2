"""Rows that ran on different scenes: grouped by scene set, never silently cut.

A paired table compares rows over the scenes every row has; rows that ran on different scene
sets (8 scenes beside 24) would be cut to their intersection without a word. Instead the rows
are grouped by the set of scenes they ran (status.json's scenes, and those with metrics): one
table per set, paired over that set. A row that ran on a larger set that contains a group's
set joins that group too, taken on the group's scenes, and its label says so ("on 8 of its 24
scenes"). With one scene set there is one table, as before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from eval.aggregate import Job, SweepTable

LISTED_SCENES = 24  # a group's heading names at most this many scenes


@dataclass(frozen=True)
class SceneGroup:
    scenes: tuple[str, ...]  # the group's scene set, sorted
    jobs: tuple[Job, ...]  # rows: jobs that ran exactly this set, then those that ran more
    wider: dict[str, int]  # job name -> its own scene count, for rows that ran more

    def label(self, job: Job, label: str) -> str:
        """``label``, with "on n of its m scenes" for a row that ran more."""
        if job.name not in self.wider:
            return label
        return f"{label} (on {len(self.scenes)} of its {self.wider[job.name]} scenes)"


def scene_set(sweep: SweepTable, job: Job) -> frozenset[str]:
    """The scenes ``job`` ran: those in its status.json and those it has metrics for."""
    scored = sweep.table.loc[sweep.table["job"] == job.name, "scene"]
    return job.scene_names | frozenset(map(str, scored))


def scene_groups(sweep: SweepTable, jobs: Sequence[Job],
                 within: Sequence[str] | None = None) -> list[SceneGroup]:
    """One group per distinct scene set of ``jobs`` (larger sets first; each set cut to
    ``within`` when given), each with the jobs whose set contains it."""
    keep = None if within is None else frozenset(map(str, within))
    sets = {j.name: scene_set(sweep, j) if keep is None else scene_set(sweep, j) & keep
            for j in jobs}
    distinct = sorted(set(sets.values()), key=lambda s: (-len(s), sorted(s)))
    groups = []
    for members in distinct:
        exact = [j for j in jobs if sets[j.name] == members]
        wider = [j for j in jobs if sets[j.name] > members]
        groups.append(SceneGroup(tuple(sorted(members)), tuple(exact + wider),
                                 {j.name: len(sets[j.name]) for j in wider}))
    return groups


def group_heading(group: SceneGroup, index: int) -> str:
    """``Scene set A: 8 scenes (s0, s1, …)``."""
    letter = chr(ord("A") + index) if index < 26 else str(index + 1)
    shown = list(group.scenes[:LISTED_SCENES])
    more = len(group.scenes) - len(shown)
    names = ", ".join(shown) + (f", … {more} more" if more else "")
    return f"Scene set {letter}: {len(group.scenes)} scene(s) ({names})"


def groups_note(groups: Sequence[SceneGroup]) -> str:
    return (f"The rows ran on {len(groups)} different scene sets, so each set has its own "
            "table, paired over its scenes; a row that ran on more scenes joins a smaller "
            "set's table on that set's scenes (its label says on how many of its own).")


def tables_per_scene_set(sweep: SweepTable, jobs: Sequence[Job], labels: dict[str, str],
                         scenes: Sequence[str] | None,
                         draw: Callable[[list[Job], Sequence[str], dict[str, str]], list[str]]
                         ) -> tuple[list[str], list[SceneGroup]]:
    """``draw(jobs, scenes, row labels)``'s table once per scene set of ``jobs`` (headed when
    there are several), and the groups."""
    groups = scene_groups(sweep, jobs, scenes)
    lines: list[str] = []
    for k, group in enumerate(groups):
        if len(groups) > 1:
            lines += [f"**{group_heading(group, k)}**", ""]
        rows = {j.name: group.label(j, labels[j.name]) for j in group.jobs}
        lines += draw(list(group.jobs), group.scenes, rows) + [""]
    return lines, groups
