"""Table 2 and the fair baseline on every engine: the bags' engine beside each other one
(table2.json's ``other_engines``, run by the batch runner), and whether the engines agree on who
beats whom."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from fuzzypi_experiments.report import fair_baseline as fair
from fuzzypi_experiments.report.common import Deviations, lines, named
from fuzzypi_experiments.runs import AXES, FUZZY_PI, PI

LABELS = {'pybullet': 'PyBullet', 'mujoco': 'MuJoCo'}
# Who beats whom: (a, b, what it says), a and b Table 2's or the fair baseline's controllers.
CONTESTS = (
    (FUZZY_PI, PI, "the paper's Fuzzy-PI beats the paper's PI"),
    (fair.TUNED_FUZZY_PI, fair.TUNED_PI, 'the tuned Fuzzy-PI beats the tuned PI'),
    (fair.TUNED_PI, FUZZY_PI, "the tuned PI beats the paper's Fuzzy-PI"),
)


@dataclass(frozen=True)
class EngineResult:
    """One engine's Table 2 and fair baseline [m]: condition -> controller -> axis."""

    engine: str
    table2: Deviations  # the experiment's controllers (table2.json's ``ours``)
    tuned: Mapping  # the fair baseline (table2.json's ``tuned``: {files, ours})

    @property
    def ours(self) -> Deviations:
        """Every controller that ran: the experiment's and the tuned ones."""
        found = self.tuned.get('ours') or {}
        return {c: {**by, **found.get(c, {})} for c, by in self.table2.items()}

    def wins(self, a: str, b: str, conditions: Sequence[str]) -> tuple[tuple[str, str], ...]:
        """The (condition, axis) where ``a`` is lower than ``b``; empty where one did not run."""
        return tuple(
            (c, x)
            for c in conditions
            if {a, b} <= set(self.ours.get(c, {}))
            for x in AXES
            if self.ours[c][a][x] < self.ours[c][b][x]
        )


@dataclass(frozen=True)
class Agreement:
    """One contest on every engine: where ``a`` beats ``b`` on each, and whether those agree."""

    said: str
    cells: int  # the condition-axes where both ran on every engine
    wins: tuple[tuple[tuple[str, str], ...], ...]  # per engine, in EngineResults' order

    @property
    def agree(self) -> bool:
        return len(set(self.wins)) == 1


def label(engine: str) -> str:
    return LABELS.get(engine, engine)


def results(table: Mapping) -> tuple[EngineResult, ...]:
    """The bags' engine first, then ``other_engines`` in table2.json's order; () without them."""
    others = table.get('other_engines') or {}
    if not others:
        return ()
    first = EngineResult(table['engine'], table['ours'], table.get('tuned') or {})
    rest = (EngineResult(e, t['ours'], t.get('tuned') or {}) for e, t in others.items())
    return (first, *rest)


def agreements(engines: Sequence[EngineResult], conditions: Sequence[str]) -> list[Agreement]:
    """Each contest whose two controllers ran on every engine."""
    out = []
    for a, b, said in CONTESTS:
        ran = [c for c in conditions if all({a, b} <= set(e.ours.get(c, {})) for e in engines)]
        if ran:
            wins = tuple(e.wins(a, b, ran) for e in engines)
            out.append(Agreement(said, len(ran) * len(AXES), wins))
    return out


def _agreement_line(agreement: Agreement, engines: Sequence[EngineResult]) -> str:
    counts = ', '.join(
        f'{label(e.engine)} {len(w)}' for e, w in zip(engines, agreement.wins, strict=True)
    )
    head = f'- Of the {agreement.cells} condition-axes, {agreement.said} on: {counts}.'
    if agreement.agree:
        return f'{head} The engines agree: yes (the same condition-axes).'
    where = '; '.join(
        f'{label(e.engine)}: {named(w) or "none"}'
        for e, w in zip(engines, agreement.wins, strict=True)
    )
    return f'{head} The engines agree: no ({where}).'


def markdown(
    engines: Sequence[EngineResult],
    conditions: Sequence[str],
    controllers: Sequence[str],
    tuned_names: Sequence[str],
    metric_start: float,
) -> str:
    """The section; '' without other engines (the report is then as it was)."""
    if len(engines) < 2:
        return ''
    bags, others = engines[0], engines[1:]
    names = ' and '.join(label(e.engine) for e in others)
    runs = [
        (c, k)
        for c in conditions
        for k in (*controllers, *tuned_names)
        if all(k in e.ours.get(c, {}) for e in engines)
    ]
    header = ' | '.join(f'{a.upper()} {label(e.engine)}' for a in AXES for e in engines)
    rows = [
        f'| {c} | {k} | '
        + ' | '.join(f'{e.ours[c][k][a]:.5f}' for a in AXES for e in engines)
        + ' |'
        for c, k in runs
    ]
    conclusions = []
    for e in engines:
        baseline = fair.fair_baseline(e.table2, e.tuned, conditions)
        if baseline.counts is not None:
            conclusions.append(f'- {label(e.engine)}: {baseline.counts.conclusion}')
    return lines(
        f'## Table 2 and the fair baseline on {label(bags.engine)} and {names}',
        '',
        f"The same runs on {names}, unchanged: the experiment's controllers and the fair "
        "baseline's tuned ones from the same experiment file and the same committed parameter "
        f"files, not tuned again for {names}. {label(bags.engine)}'s as in the tables above; "
        f"{names}'s run in process by the batch runner (`batch_run --engine`), whose numbers "
        "equal those of a lockstep graph run on the same engine bit for bit (the project's "
        'guarantee, tested on both engines). Mean abs(desired - measured) from '
        f'{metric_start:g} s [m]:',
        '',
        f'| condition | controller | {header} |',
        '| --- | --- |' + ' --- |' * (len(AXES) * len(engines)),
        rows,
        '',
        [_agreement_line(a, engines) for a in agreements(engines, conditions)],
        conclusions,
    )
