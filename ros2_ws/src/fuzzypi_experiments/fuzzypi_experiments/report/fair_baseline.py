"""The fair baseline: the study-tuned PI and Fuzzy-PI (experiment.yaml ``tuned:``) beside the
paper's, who beats whom per condition and axis, and the conclusion those counts give."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from fuzzypi_experiments.report.common import Deviations, lines, named, source_note
from fuzzypi_experiments.runs import AXES, FUZZY_PI, PI

TUNED_PI, TUNED_FUZZY_PI = 'tuned_pi', 'tuned_fuzzy_pi'  # experiment.yaml's tuned: names


@dataclass(frozen=True)
class Row:
    """One condition and axis: the paper's two controllers and each tuned one [m]."""

    condition: str
    axis: str
    pi: float
    fuzzy: float
    tuned: tuple[float | None, ...]  # in the order of FairBaseline.names; None: not run


@dataclass(frozen=True)
class Counts:
    """Over the condition-axes where both tuned controllers ran."""

    n_cells: int
    paper_better: int  # the paper's Fuzzy-PI beats the paper's PI
    tuned_better: int  # the tuned Fuzzy-PI beats the tuned PI
    tuned_pi_beats_paper_fuzzy: int
    conclusion: str


@dataclass(frozen=True)
class FairBaseline:
    names: tuple[str, ...]  # the tuned controllers, in the experiment file's order
    files: tuple[str, ...]  # their parameter files
    rows: tuple[Row, ...]
    counts: Counts | None  # None: not both tuned controllers ran
    source: str = ''  # table2.json's tuned.source: batch (in process, no bags) or bags


def conclusion(
    wins: Sequence[tuple[str, str]],
    losses: Sequence[tuple[str, str]],
    tuned_pi_beats_paper_fuzzy: int,
) -> str:
    """What the tuned pair says of the paper's conclusion (Fuzzy-PI beats PI)."""
    if not losses:
        text = (
            "The paper's conclusion stands against the fair baseline: the tuned Fuzzy-PI beats "
            'the tuned PI on every condition and axis.'
        )
    elif not wins:
        text = (
            "Against the fair baseline the paper's conclusion is reversed: the tuned PI is at "
            'least as good as the tuned Fuzzy-PI on every condition and axis.'
        )
    else:
        text = (
            "Against the fair baseline the paper's conclusion holds only in part: the tuned "
            f'Fuzzy-PI beats the tuned PI on {named(wins)}, not on {named(losses)}.'
        )
    if tuned_pi_beats_paper_fuzzy:
        n = len(wins) + len(losses)
        text += (
            f" A tuned PI alone already beats the paper's Fuzzy-PI on {tuned_pi_beats_paper_fuzzy} "
            f'of {n}, so part of what the paper credits to the fuzzy scheduling is tuning.'
        )
    return text


def fair_baseline(ours: Deviations, tuned: Mapping, conditions: Sequence[str]) -> FairBaseline:
    """``ours``: Table 2's ``ours``; ``tuned``: table2.json's ``tuned`` (``{}``: no runs)."""
    found = tuned.get('ours') or {}
    names = tuple(dict.fromkeys(k for c in conditions for k in found.get(c, {})))
    cells = [(c, a) for c in conditions for a in AXES if c in found]
    rows = tuple(
        Row(
            c,
            a,
            ours[c][PI][a],
            ours[c][FUZZY_PI][a],
            tuple(found[c][k][a] if k in found[c] else None for k in names),
        )
        for c, a in cells
    )
    files = tuple(str(f) for f in (tuned.get('files') or {}).values())
    both = [(c, a) for c, a in cells if {TUNED_PI, TUNED_FUZZY_PI} <= set(found[c])]
    if not both:
        return FairBaseline(names, files, rows, None, str(tuned.get('source') or ''))
    wins = [(c, a) for c, a in both if found[c][TUNED_FUZZY_PI][a] < found[c][TUNED_PI][a]]
    losses = [(c, a) for c, a in both if (c, a) not in wins]
    beats = sum(1 for c, a in both if found[c][TUNED_PI][a] < ours[c][FUZZY_PI][a])
    counts = Counts(
        n_cells=len(both),
        paper_better=sum(1 for c, a in both if ours[c][FUZZY_PI][a] < ours[c][PI][a]),
        tuned_better=len(wins),
        tuned_pi_beats_paper_fuzzy=beats,
        conclusion=conclusion(wins, losses, beats),
    )
    return FairBaseline(names, files, rows, counts, str(tuned.get('source') or ''))


def markdown(baseline: FairBaseline, metric_start: float) -> str:
    heading = '## The fair baseline: a tuned PI and a tuned Fuzzy-PI'
    if not baseline.rows:
        return lines(
            heading,
            '',
            'No run of a tuned controller was recorded (no `tuned` in the experiment file, or '
            '`run_experiment.sh --no-tuned`).',
        )
    files = ', '.join(f'`{f}`' for f in baseline.files)
    rows = [
        f'| {r.condition}, {r.axis.upper()} | {r.pi:.5f} | {r.fuzzy:.5f} | '
        + ' | '.join('-' if v is None else f'{v:.5f}' for v in r.tuned)
        + ' |'
        for r in baseline.rows
    ]
    counts = baseline.counts
    summary = (
        []
        if counts is None
        else [
            f"- Of the {counts.n_cells} condition-axes, the paper's Fuzzy-PI beats the paper's PI "
            f'on {counts.paper_better}, the tuned Fuzzy-PI beats the tuned PI on '
            f"{counts.tuned_better}, and the tuned PI beats the paper's Fuzzy-PI on "
            f'{counts.tuned_pi_beats_paper_fuzzy}.',
            f'- {counts.conclusion}',
        ]
    )
    return lines(
        heading,
        '',
        "The paper's PI has gains set by hand. `make study` (`config/studies/default.yaml`, "
        'docs/studies.md) tuned a PI and a Fuzzy-PI with the same budget, on other scenarios and '
        'a robot with sensor noise, delay and compliant legs; their committed parameter files '
        f"({files}) run here unchanged (`fuzzy_pi_node --params-file`), on the paper's reach "
        "without that realism, as the paper's controllers do. Mean abs(desired - measured) from "
        f'{metric_start:g} s [m]:',
        '',
        '| condition, axis | PI (paper) | Fuzzy-PI (paper) | ' + ' | '.join(baseline.names) + ' |',
        '| --- | --- | --- |' + ' --- |' * len(baseline.names),
        rows,
        source_note({'source': baseline.source}),
        '',
        summary,
    )
