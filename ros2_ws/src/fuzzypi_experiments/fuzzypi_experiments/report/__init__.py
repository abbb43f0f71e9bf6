"""results/report.md, every number and count in it from the data.

One module per section, each a function from typed values to Markdown, in the report's order:

- ``table2``: Table 2, ours beside the paper's;
- ``comparison``: Fuzzy-PI against PI per condition and axis;
- ``estimate``: Table 2 on the estimated torso state, and the estimator's accuracy;
- ``fair_baseline``: the study-tuned PI and Fuzzy-PI, and the conclusion their counts give;
- ``engines``: Table 2 and the fair baseline on every engine, where table2.json has
  ``other_engines`` (none: no section);
- ``parity``: the humanoid's figures on both engines, measured by the analysis or read from
  ``make parity``'s page (table2.json's ``engine_parity``);
- ``compensation``: the runs with the torso's motion cancelled at the hand;
- ``run_table``: each run's length, saturation and disturbance peaks;
- ``method``: how the numbers were obtained;
- ``differences``: what differs from the paper and why, with the lines of ``gain_schedule``,
  ``torso_lean`` and ``ablation``;
- ``figure_list``: the figures.

Sections are separated by one blank line.
"""

from __future__ import annotations

from pathlib import Path

from fuzzypi_experiments.report import (
    ablation,
    comparison,
    compensation,
    differences,
    engines,
    estimate,
    fair_baseline,
    figure_list,
    gain_schedule,
    method,
    parity,
    run_table,
    table2,
    torso_lean,
)
from fuzzypi_experiments.runs import FUZZY_PI, RunSeries, run_name


def report_markdown(
    table: dict,
    runs: dict[str, RunSeries],
    experiment: dict,
    figures: list[Path],
    out: Path,
) -> str:
    """The report from table2.json's dict, the paper's runs read from the bags, the experiment
    file and the figures written into ``out``."""
    conditions, controllers = list(experiment['conditions']), list(experiment['controllers'])
    ours, paper = table['ours'], table['paper']
    metric_start = table['metric_start_s']
    tuned, comp = table.get('tuned') or {}, table.get('compensated') or {}

    def run(condition: str, controller: str) -> RunSeries:
        return runs[run_name(condition, controller)]

    lags = gain_schedule.lags(run, conditions)
    leans = torso_lean.leans(run, conditions, lags)
    sections = [
        table2.markdown(table['metric'], ours, paper, conditions, controllers),
        comparison.markdown(comparison.comparisons(ours, conditions)),
        estimate.markdown(ours, table.get('estimate'), conditions, controllers),
        fair_baseline.markdown(fair_baseline.fair_baseline(ours, tuned, conditions), metric_start),
        engines.markdown(
            engines.results(table),
            conditions,
            controllers,
            list((tuned.get('files') or {}).keys()),
            metric_start,
        ),
        parity.markdown(table.get('engine_parity')),
        compensation.markdown(
            compensation.compensated(ours, tuned, comp, conditions),
            metric_start,
            [lean.degrees for lean in leans],
        ),
        run_table.markdown(table['runs']),
        method.markdown(runs, table['runs'], experiment, metric_start),
        differences.markdown(
            ours,
            paper,
            conditions,
            run,
            lag_lines=gain_schedule.lag_lines(lags),
            why_lines=gain_schedule.why_lines(
                gain_schedule.gain_drop(run(conditions[-1], FUZZY_PI))
            ),
            lean_lines=torso_lean.lean_lines(leans),
            ablation_lines=ablation.ablation_lines(ablation.ablations(ours, conditions)),
        ),
        figure_list.markdown(figures, out),
    ]
    return '\n\n'.join(s for s in sections if s) + '\n'


def write_report(
    table: dict,
    runs: dict[str, RunSeries],
    experiment: dict,
    figures: list[Path],
    out: Path,
) -> Path:
    """``out/report.md`` (:func:`report_markdown`)."""
    path = out / 'report.md'
    path.write_text(report_markdown(table, runs, experiment, figures, out))
    return path
