"""Engine parity: the humanoid's figures on PyBullet beside MuJoCo's (table2.json's
``engine_parity``: the page ``make parity`` wrote and its stamp's line, ``made``; none: a line
saying how to make it). ``make demo`` shows it and does not measure it again: those cases take
minutes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from fuzzypi_experiments.parity_figures import figures_from_json
from fuzzypi_experiments.parity_figures import markdown as parity_table
from fuzzypi_experiments.report.common import lines

HEADING = '## Engine parity: PyBullet and MuJoCo'


def markdown(parity: Mapping[str, Any] | None) -> str:
    if not parity:
        return lines(
            HEADING,
            '',
            'No engine parity table yet: `make parity` measures it into '
            '`docs/results/engine_parity.json`, which the next analysis shows here.',
        )
    figures = figures_from_json(parity['figures'])
    goals = [f for f in figures if f.goal]
    met = sum(1 for f in goals if f.met)
    return lines(
        HEADING,
        '',
        f'{parity["made"]}, not by this run (`make parity` measures them again), '
        f'read from `{parity["file"]}`: the same cases from the same parameters on both '
        'engines. Goals where the issue set them: static figures within 2 mm and 5 %, arm '
        f'tracking within 1 %; the dynamic figures as they are. Goals met: {met} of {len(goals)}.',
        '',
        parity_table(figures),
    )
