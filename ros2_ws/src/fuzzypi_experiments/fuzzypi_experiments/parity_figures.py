"""engine_parity's figures: one measured quantity on both engines, judged against its goal, and
the table and JSON rows they are written as (``engine_parity`` measures them; the demo's report
shows the page it wrote, ``report.parity``)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from fuzzypi_experiments.runs import AnalysisError

MEASURED = 'measure'  # table2.json's engine_parity.source, analyze --parity: measured by it


@dataclass(frozen=True)
class Figure:
    """One measured quantity on both engines."""

    case: str
    name: str
    unit: str
    values: dict[str, float]  # engine -> value
    goal: str = ''  # '' none; 'abs' within ``limit`` in its unit; 'rel' within ``limit`` relative
    limit: float = 0.0

    @property
    def difference(self) -> float:
        return self.values['mujoco'] - self.values['pybullet']

    @property
    def relative(self) -> float:
        base = self.values['pybullet']
        return self.difference / abs(base) if base else math.nan

    @property
    def met(self) -> bool | None:
        if not self.goal:
            return None
        off = abs(self.difference) if self.goal == 'abs' else abs(self.relative)
        return bool(off <= self.limit)


def _num(value: float) -> str:
    return f'{value:.5g}'


def markdown(figures: list[Figure]) -> list[str]:
    lines = [
        '| case | figure | unit | PyBullet | MuJoCo | MuJoCo - PyBullet | relative | goal | met |',
        '| --- | --- | --- | --- | --- | --- | --- | --- | --- |',
    ]
    for f in figures:
        goal = ''
        if f.goal == 'abs':
            goal = f'within {f.limit:g} {f.unit}'
        elif f.goal == 'rel':
            goal = f'within {f.limit:.0%}'
        met = {None: '', True: 'yes', False: 'no'}[f.met]
        rel = '' if math.isnan(f.relative) else f'{f.relative:+.1%}'
        case, name = (text.replace('|', '\\|') for text in (f.case, f.name))  # cells
        lines.append(
            f'| {case} | {name} | {f.unit} | {_num(f.values["pybullet"])} | '
            f'{_num(f.values["mujoco"])} | {_num(f.difference)} | {rel} | {goal} | {met} |'
        )
    return lines


def figures_from_json(rows: list[Mapping[str, Any]]) -> list[Figure]:
    """The figures of :func:`as_json`'s rows (what ``--out`` and ``--docs`` wrote)."""
    try:
        return [
            Figure(
                str(r['case']),
                str(r['name']),
                str(r['unit']),
                {str(k): float(v) for k, v in r['values'].items()},
                str(r.get('goal') or ''),
                float(r.get('limit') or 0.0),
            )
            for r in rows
        ]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise AnalysisError(
            f'engine parity figures: not as engine_parity writes them: {exc!r}'
        ) from exc


def goals_sentence(figures: list[Figure]) -> str:
    """What the goals are and how many the ``figures`` meet: the page's and the report's words."""
    goals = [f for f in figures if f.goal]
    met = sum(1 for f in goals if f.met)
    return (
        'Goals where the issue set them: static figures within 2 mm and 5 %, arm tracking within '
        '1 %; the dynamic figures as they are, never tuned per controller. '
        f'Goals met: {met} of {len(goals)}.'
    )


def as_json(figures: list[Figure]) -> list[dict[str, Any]]:
    """The figures as JSON values (a relative difference to a zero is null)."""
    rows = []
    for f in figures:
        rel = None if math.isnan(f.relative) else f.relative
        rows.append({**asdict(f), 'difference': f.difference, 'relative': rel, 'met': f.met})
    return rows
