"""One study on several physics engines: each comparison's verdict on each engine, and whether they
agree (``study --compare-engines DIR DIR ...``).

Reads finished studies' ``summary.json`` (``config/studies/default.yaml`` on PyBullet and
``config/studies/mujoco.yaml``, the same study on MuJoCo), checks that they are one study but for
the engine (the same seed, budget, objectives, realism, scenarios, seeds and comparisons), and
writes a table: per comparison, the objective's verdict on the test set and across scenarios on
each engine, and whether the engines agree. Every verdict is the summary's; nothing is judged
here.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fuzzypi_experiments.results_pages import make_stamp

from fuzzypi_studies.jobs import study_engine
from fuzzypi_studies.study_file import StudyError, load_study
from fuzzypi_studies.summary import SCORE, project_root

SUMMARY = 'summary.json'
# What must be equal for two summaries to be one study on two engines.
SAME = (
    'quick', 'seed', 'sampler', 'trials_per_family', 'batch', 'objectives', 'select', 'realism',
    'train', 'test', 'units', 'bootstrap', 'replicates', 'replicate_seeds', 'test_scenarios',
)  # fmt: skip
NOT_ANSWERED = 'not answered'
LABELS = {'pybullet': 'PyBullet', 'mujoco': 'MuJoCo'}


@dataclass(frozen=True)
class Verdict:
    """One comparison's objective a - b on one engine (None: not answered there)."""

    verdict: str
    mean: float | None = None
    lo: float | None = None
    hi: float | None = None

    def cell(self) -> str:
        if self.mean is None:
            return self.verdict
        return f'{self.verdict} ({self.mean:+.3f} [{self.lo:+.3f}, {self.hi:+.3f}])'


@dataclass(frozen=True)
class Row:
    """One comparison on every engine, in the order of the studies given."""

    question: str
    a: str
    b: str
    test: tuple[Verdict, ...]  # on the test set
    across: tuple[Verdict, ...]  # across scenarios (the scenarios resampled)

    @property
    def agree(self) -> bool:
        return len({v.verdict for v in self.test}) == 1

    @property
    def agree_across(self) -> bool:
        return len({v.verdict for v in self.across}) == 1


def read_summary(path: Path) -> dict[str, Any]:
    """A study's summary.json: ``path`` itself, or ``path/summary.json`` for its folder."""
    file = path / SUMMARY if path.is_dir() else path
    try:
        data = json.loads(file.read_text())
    except OSError as exc:
        raise StudyError(f'{file}: cannot read a study summary: {exc.strerror}') from exc
    except json.JSONDecodeError as exc:
        raise StudyError(f'{file}: not valid JSON: {exc}') from exc
    if not isinstance(data, dict) or 'comparisons' not in data:
        raise StudyError(f'{file}: not a study summary (no comparisons)')
    return data


def engine_of(summary: Mapping[str, Any]) -> str:
    """The summary's ``engine``; a summary written before it had one: its study file's."""
    if 'engine' in summary:
        return str(summary['engine'])
    return study_engine(load_study(summary['study_file']))


def _verdict(d: Mapping[str, Any] | None) -> Verdict:
    if not d:
        return Verdict(NOT_ANSWERED)
    return Verdict(str(d['verdict']), float(d['mean']), float(d['lo']), float(d['hi']))


def rows(summaries: Sequence[Mapping[str, Any]], names: Sequence[str]) -> list[Row]:
    """Each comparison on every study (``names``: what each is called in an error)."""
    if len(summaries) < 2:
        raise StudyError('--compare-engines: expected two studies or more')
    first = summaries[0]
    for name, s in zip(names[1:], summaries[1:], strict=True):
        for key in SAME:
            if s.get(key) != first.get(key):
                raise StudyError(
                    f"{name}: {key} differs from {names[0]}'s: not the same study on another engine"
                )
        pairs = [(c['a'], c['b']) for c in s['comparisons']]
        if pairs != [(c['a'], c['b']) for c in first['comparisons']]:
            raise StudyError(f"{name}: its comparisons are not {names[0]}'s")
    out = []
    for i, c in enumerate(first['comparisons']):
        each = [s['comparisons'][i] for s in summaries]
        out.append(
            Row(
                str(c['question']),
                str(c['a']),
                str(c['b']),
                tuple(_verdict((e.get('metrics') or {}).get(SCORE)) for e in each),
                tuple(_verdict((e.get('across_scenarios') or {}).get(SCORE)) for e in each),
            )
        )
    return out


def _yes(flag: bool) -> str:
    return 'yes' if flag else 'no'


def markdown(summaries: Sequence[Mapping[str, Any]], names: Sequence[str]) -> str:
    """The table, with a line on what was compared and how many verdicts agree."""
    table = rows(summaries, names)
    engines = [engine_of(s) for s in summaries]
    if len(set(engines)) != len(engines):
        raise StudyError(f'--compare-engines: the studies ran on {engines}: one engine twice')
    labels = [LABELS.get(e, e) for e in engines]
    studies = ', '.join(
        f'`{s["name"]}` ({label}, {s["study_file"]})'
        for s, label in zip(summaries, labels, strict=True)
    )
    head = ' | '.join(labels)
    lines = [
        f'# Study verdicts on {" and ".join(labels)}',
        '',
        f'The same study on each engine: {studies}; the same seed, budget, scenarios, realism and '
        f'seeds ({summaries[0]["units"]} paired test runs per controller). Each verdict is the '
        "study's on the objective a - b (lower is better), its mean and 95 % interval; agree: "
        'the same verdict on every engine.',
        '',
        f'| question | a | b | test set: {head} | agree | across scenarios: {head} | agree |',
        '| --- | --- | --- |'
        + ' --- |' * len(labels)
        + ' --- |'
        + ' --- |' * len(labels)
        + ' --- |',
    ]
    for r in table:
        lines.append(
            f'| {r.question} | {r.a} | {r.b} | '
            + ' | '.join(v.cell() for v in r.test)
            + f' | {_yes(r.agree)} | '
            + ' | '.join(v.cell() for v in r.across)
            + f' | {_yes(r.agree_across)} |'
        )
    n = len(table)
    lines += [
        '',
        f'The engines agree on {sum(r.agree for r in table)} of {n} verdicts on the test set and '
        f'on {sum(r.agree_across for r in table)} of {n} across scenarios.',
    ]
    return '\n'.join(lines) + '\n'


def compare(paths: Sequence[Path], out: Path) -> str:
    """Read the studies at ``paths``, write the table to ``out`` under a line saying where, when
    and from what commit it was made (as the other generated pages); returns it."""
    summaries = [read_summary(p) for p in paths]
    line = make_stamp(project_root()).line('study --compare-engines')
    text = f'{line}\n\n' + markdown(summaries, [str(p) for p in paths])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return text
