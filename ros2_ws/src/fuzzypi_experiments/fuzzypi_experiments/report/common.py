"""What the report's sections share: the shape of Table 2's numbers and a few phrases."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

# condition -> controller -> axis -> mean abs(desired - measured) [m], as in table2.json
Deviations = Mapping[str, Mapping[str, Mapping[str, float]]]


# table2.json's tuned/compensated/estimate `source` of runs made in process (analyze --tuned-runs
# batch, --estimated-runs batch)
BATCH_SOURCE = 'batch'
BATCH_NOTE = (
    'These runs came from the in-process batch (`fuzzypi_experiments.batch`: the same numbers '
    "as the lockstep graph's, bit for bit, tests/test_experiment.py) and have no bags."
)


def source_note(section: Mapping) -> list[str]:
    """The sentence that says a tuned, compensated or estimate section came from the in-process
    batch (its table2.json ``source``), as a paragraph of its own; [] for runs read from bags."""
    return ['', BATCH_NOTE] if section.get('source') == BATCH_SOURCE else []


def paper_value(paper: Deviations, condition: str, controller: str, axis: str) -> float | None:
    """The paper's Table 2 cell, None where the paper has no such run."""
    return paper.get(condition, {}).get(controller, {}).get(axis)


def named(pairs: Iterable[tuple[str, str]]) -> str:
    """(condition, axis) pairs as ``mass Z, no_mass X``."""
    return ', '.join(f'{c} {a.upper()}' for c, a in pairs)


def axes_list(axes: Iterable[str]) -> str:
    return ', '.join(a.upper() for a in axes)


def or_dash(value: float | None, spec: str) -> str:
    return '-' if value is None else format(value, spec)


def lines(*parts: str | Iterable[str]) -> str:
    """One section's Markdown: the lines given, a list of lines flattened in place."""
    out: list[str] = []
    for part in parts:
        if isinstance(part, str):
            out.append(part)
        else:
            out.extend(part)
    return '\n'.join(out)
