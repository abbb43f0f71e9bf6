"""The experiment file (config/experiment.yaml): its conditions x controllers as cases."""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from fuzzypi_experiments.params import resolve_path


@dataclass(frozen=True)
class Case:
    """One run of the experiment: a payload and a controller mode."""

    condition: str
    payload_mass: float
    controller: str
    controller_parameters: tuple[tuple[str, object], ...] = ()  # fuzzy_pi_node overrides

    @property
    def name(self) -> str:
        return f'{self.condition}_{self.controller}'


def experiment_cases(experiment_file: str = 'config/experiment.yaml') -> tuple[list[Case], dict]:
    """The cases of config/experiment.yaml, in the order run_experiment.sh runs them."""
    experiment = yaml.safe_load(resolve_path(experiment_file).read_text())
    cases = [
        Case(condition, float(mass), controller, tuple(overrides.items()))
        for condition, mass in experiment['conditions'].items()
        for controller, overrides in experiment['controllers'].items()
    ]
    return cases, experiment
