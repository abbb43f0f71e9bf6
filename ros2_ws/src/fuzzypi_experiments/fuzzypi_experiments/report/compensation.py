"""Beyond the paper: the runs whose IK cancels the torso's motion at the hand (experiment.yaml
``compensated:``) beside the paper's controllers and the fair baseline's tuned ones."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from fuzzypi_experiments.report.common import Deviations, lines, source_note
from fuzzypi_experiments.runs import AXES, FUZZY_PI, PI


@dataclass(frozen=True)
class Row:
    """One condition and axis [m]; None: that controller did not run there."""

    condition: str
    axis: str
    pi: float
    fuzzy: float
    baseline: tuple[float | None, ...]  # in the order of Compensated.baseline_names
    compensated: tuple[float | None, ...]  # in the order of Compensated.names


@dataclass(frozen=True)
class Compensated:
    names: tuple[str, ...]  # the compensated controllers
    baseline_names: tuple[str, ...]  # the fair baseline's tuned controllers beside them
    files: tuple[str, ...]  # the compensated controllers' parameter files
    rows: tuple[Row, ...]
    source: str = ''  # table2.json's compensated.source: batch (in process, no bags) or bags


def compensated(
    ours: Deviations, tuned: Mapping, comp: Mapping, conditions: Sequence[str]
) -> Compensated:
    """``tuned``, ``comp``: table2.json's ``tuned`` and ``compensated`` (``{}``: no runs)."""
    found = comp.get('ours') or {}
    baseline = tuned.get('ours') or {}
    names = tuple(dict.fromkeys(k for c in conditions for k in found.get(c, {})))
    base_names = tuple(dict.fromkeys(k for c in conditions for k in baseline.get(c, {})))

    def cells(by: Mapping, c: str, keys: Sequence[str], a: str) -> tuple[float | None, ...]:
        return tuple(by[c][k][a] if k in by.get(c, {}) else None for k in keys)

    rows = tuple(
        Row(
            c,
            a,
            ours[c][PI][a],
            ours[c][FUZZY_PI][a],
            cells(baseline, c, base_names, a),
            cells(found, c, names, a),
        )
        for c in conditions
        if c in found
        for a in AXES
    )
    files = tuple(str(f) for f in (comp.get('files') or {}).values())
    return Compensated(names, base_names, files, rows, str(comp.get('source') or ''))


def markdown(values: Compensated, metric_start: float, lean_degrees: Sequence[float]) -> str:
    """``lean_degrees``: the torso's lean in the paper's PI runs, per condition [deg]."""
    heading = "## Beyond the paper: the torso's motion cancelled at the hand"
    if not values.rows:
        return lines(
            heading,
            '',
            'No run with the torso compensation was recorded (no `compensated` in the experiment '
            'file, or `run_experiment.sh --no-tuned`).',
        )
    files = ', '.join(f'`{f}`' for f in values.files)
    columns = ''.join(f'{k} | ' for k in values.baseline_names) + ' | '.join(
        f'{k} (beyond the paper)' for k in values.names
    )
    rows = [
        f'| {r.condition}, {r.axis.upper()} | {r.pi:.5f} | {r.fuzzy:.5f} | '
        + ' | '.join('-' if v is None else f'{v:.5f}' for v in r.baseline + r.compensated)
        + ' |'
        for r in values.rows
    ]
    lean = ' / '.join(f'{d:.2f}' for d in lean_degrees) or '-'
    return lines(
        heading,
        '',
        'Not in the paper. The IK treats the torso as still during a control step; with '
        "ik_node's `torso_compensation` it solves for the hand's world velocity minus what the "
        "torso's own motion gives the hand (`v_torso + w_torso x r_hand`, from `/torso/twist`). "
        'The study tuned a PI and a Fuzzy-PI with velocity feed-forward and this compensation '
        'with the same budget as the others (`pi_ff_comp`, `fuzzy_pi_ff_comp`); their committed '
        f"files ({files}, each with an `ik_node` section) run here on the paper's reach. Mean "
        f"abs(desired - measured) from {metric_start:g} s [m], beside the paper's controllers "
        'and the fair baseline:',
        '',
        f'| condition, axis | PI (paper) | Fuzzy-PI (paper) | {columns} |',
        '| --- | --- | --- |' + ' --- |' * (len(values.baseline_names) + len(values.names)),
        rows,
        source_note({'source': values.source}),
        '',
        '- These runs differ from the tuned PI and Fuzzy-PI by the feed-forward as well as by the '
        f'compensation, and on this reach the torso hardly moves (it leans by {lean} deg at most '
        "in the paper's runs above), so there is little for the compensation to cancel: what it "
        'does against a push, measured pushed against calm and with against without it, and its '
        "share on the study's held-out scenarios (the study's comparisons `pi_ff_comp - pi_ff`, "
        '`fuzzy_pi_ff_comp - fuzzy_pi_ff`) are in docs/torso-compensation.md.',
    )
