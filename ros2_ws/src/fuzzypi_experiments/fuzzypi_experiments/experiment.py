"""The experiment file (config/experiment.yaml): its conditions x controllers as cases."""

from __future__ import annotations

from dataclasses import dataclass, replace

import yaml

from fuzzypi_experiments.params import resolve_path

ESTIMATED = '_estimated'  # run-name suffix of a run on the estimated torso state


@dataclass(frozen=True)
class Case:
    """One run of the experiment: a payload and a controller mode."""

    condition: str
    payload_mass: float
    controller: str
    controller_parameters: tuple[tuple[str, object], ...] = ()  # fuzzy_pi_node overrides
    # truth: sim_node publishes /torso/* (the paper's runs); estimator: estimator_node does
    torso_state: str = 'truth'
    # fuzzy_pi_node parameter files given after config/fuzzy_pi.yaml (a tuned run: tuned_cases)
    params_files: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        suffix = ESTIMATED if self.torso_state == 'estimator' else ''
        return f'{self.condition}_{self.controller}{suffix}'


def experiment_cases(experiment_file: str = 'config/experiment.yaml') -> tuple[list[Case], dict]:
    """The cases of config/experiment.yaml, in the order run_experiment.sh runs them."""
    experiment = yaml.safe_load(resolve_path(experiment_file).read_text())
    cases = [
        Case(condition, float(mass), controller, tuple(overrides.items()))
        for condition, mass in experiment['conditions'].items()
        for controller, overrides in experiment['controllers'].items()
    ]
    return cases, experiment


def estimated_cases(cases: list[Case], experiment: dict) -> list[Case]:
    """The cases run again on the estimated torso state: those of the controllers that
    config/experiment.yaml's ``estimator.controllers`` lists, named ``<case>_estimated``."""
    wanted = (experiment.get('estimator') or {}).get('controllers') or []
    return [replace(c, torso_state='estimator') for c in cases if c.controller in wanted]


TUNED, COMPENSATED = 'tuned', 'compensated'  # the sections of study-tuned controllers


def tuned_cases(experiment: dict, section: str = TUNED) -> list[Case]:
    """The runs of config/experiment.yaml's ``tuned`` (or ``compensated``: beyond the paper, with
    the IK's torso compensation) controllers, in every condition: each a controller name -> the
    parameter file a study wrote (fuzzy_pi_node and ik_node take it with ``--params-file``),
    named ``<condition>_<controller>``."""
    return [
        Case(condition, float(mass), name, params_files=(str(file),))
        for condition, mass in experiment['conditions'].items()
        for name, file in (experiment.get(section) or {}).items()
    ]
