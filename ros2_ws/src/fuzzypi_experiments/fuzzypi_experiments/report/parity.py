"""Engine parity: the humanoid's figures on PyBullet beside MuJoCo's (table2.json's
``engine_parity``): measured by the analysis itself (``source`` ``measure``, what ``make demo``
does), or read from the page ``make parity`` wrote (``source``: that file; ``made``: its stamp's
line); none: a line saying how to make it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from fuzzypi_experiments.parity_figures import MEASURED, figures_from_json, goals_sentence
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
    if parity.get('source') == MEASURED:
        made = "Measured by this analysis (`engine_parity`'s cases, as `make parity` runs them)"
    else:
        made = (
            f'{parity["made"]}, not by this run (`make parity` measures them again), read from '
            f'`{parity["source"]}`'
        )
    return lines(
        HEADING,
        '',
        f'{made}: the same cases from the same parameters on both engines. '
        f'{goals_sentence(figures)}',
        '',
        parity_table(figures),
    )
