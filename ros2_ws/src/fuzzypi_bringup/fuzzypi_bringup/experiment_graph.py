"""The experiment's graph: which nodes one run starts, in which order, with which arguments.

:func:`load_experiment` reads config/experiment.yaml and the command line's choices into an
:class:`Experiment`; :func:`graph_nodes` gives the nodes of one :class:`Run` as
``scripts/run_node.sh`` starts them (no process is started here: :mod:`fuzzypi_bringup.
run_experiment` does that).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml
from fuzzypi_experiments.experiment import (
    COMPENSATED,
    Case,
    estimated_cases,
    experiment_cases,
    tuned_cases,
)

RECORDER = 'recorder'
SIM = 'sim'
VIEW = 'view'
# The files of the scene (fuzzypi_viz): the robot, the sim's payload, the scene's own settings.
SCENE_FILES = ('config/robot.yaml', 'config/sim.yaml', 'config/foxglove.yaml')
# --realtime: what the recorder stores: the states, the commands and the sim's tick rows, enough
# to count the ticks answered in time from the bag (fuzzypi_experiments.realtime_figures).
REALTIME_TOPICS = ('/joint_states', '/arm_controller/commands', '/sim_node/ticks')
REALTIME_PARAMS = 'config/realtime.yaml'  # the sim's and the controllers' scheduling
REALTIME_CMD_TIMEOUT = 0.1  # s: ik_node ramps the arm to rest when the controller goes quiet


class ExperimentError(RuntimeError):
    """The experiment cannot be run as asked (exit code 2)."""


@dataclass(frozen=True)
class Experiment:
    """What config/experiment.yaml and the command line ask for."""

    file: Path
    cases: list[Case]
    duration: str  # s of sim time, passed to sim_node's stop_after as written
    record_topics: tuple[str, ...]
    recorder_parameters: tuple[tuple[str, str], ...] = ()  # bag_record overrides (`recorder:`)
    estimator_topics: tuple[str, ...] = ()  # recorded besides record_topics in estimated runs
    view: bool = False  # --view: foxglove_bridge beside each run
    view_port: int | None = None  # its port (None: config/foxglove.yaml's)
    realtime: bool = False  # --realtime: the sim on the wall clock, arm_controllers
    load: int = 0  # --load: CPU hogs per CPU beside each realtime run (benchmarks.load)
    engine: str | None = None  # --engine: the sim's physics engine (None: config/sim.yaml's)
    jobs: int = 1  # the file's `jobs`: lockstep graph runs at once (run_experiment --jobs)


@dataclass(frozen=True)
class Run:
    """One graph run: a case, where its bag and its logs go, the DDS domain of its nodes."""

    case: Case
    bag: Path
    log_dir: Path
    domain: str | None = None  # ROS_DOMAIN_ID of every node of the run (None: the runner's)

    @property
    def name(self) -> str:
        return self.case.name


def load_experiment(
    file: Path, duration: str | None, estimator: bool = True, tuned: bool = True
) -> Experiment:
    if not file.is_file():
        raise ExperimentError(f'no experiment file {file}')
    try:
        cases, doc = experiment_cases(str(file))
        if estimator:
            cases += estimated_cases(cases, doc)
        if tuned:
            cases += tuned_cases(doc) + tuned_cases(doc, COMPENSATED)
        duration = str(doc['duration']) if duration is None else duration
        topics = doc.get('record_topics') or []
        recorder = dict(doc.get('recorder') or {})
        estimator_topics = tuple((doc.get('estimator') or {}).get('record_topics') or [])
        jobs = doc.get('jobs', 1)
    except (yaml.YAMLError, KeyError, TypeError, AttributeError, ValueError) as exc:
        raise ExperimentError(f'{file}: not a valid experiment file: {exc!r}') from exc
    try:
        float(duration)
    except ValueError:
        raise ExperimentError(f'duration must be a number of seconds, got {duration!r}') from None
    if not isinstance(topics, list) or not all(isinstance(t, str) for t in topics):
        raise ExperimentError(f'{file}: record_topics must be a list of topic names')
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ExperimentError(f'{file}: jobs must be a whole number >= 1, got {jobs!r}')
    recorder_parameters = tuple((str(k), str(v)) for k, v in recorder.items())
    return Experiment(
        file,
        cases,
        duration,
        tuple(topics),
        recorder_parameters,
        tuple(map(str, estimator_topics)),
        jobs=jobs,
    )


def graph_nodes(run: Run, experiment: Experiment) -> list[tuple[str, str, str, list[str]]]:
    """(name, package, executable, arguments) of the nodes of one run, in start order: the
    recorder, ik_node, fuzzy_pi_node, estimator_node in an estimated run, and sim_node last (it
    starts stepping once the others are there, the recorder included:
    ``lockstep_min_subscribers:=2``)."""
    estimated = run.case.torso_state == 'estimator'
    topics = REALTIME_TOPICS if experiment.realtime else experiment.record_topics
    if estimated and topics:
        topics += tuple(t for t in experiment.estimator_topics if t not in topics)
    scene_files = [a for f in SCENE_FILES for a in ('--params-file', f)]
    # The scene's files go first: rcl lets a node's section override '/**' only when the '/**'
    # section came first, so the run's payload_mass below wins over sim.yaml's.
    recorder_parameters = experiment.recorder_parameters
    if experiment.realtime:  # the recorder stores the two topics only: no scene to derive
        recorder_parameters = tuple((k, v) for k, v in recorder_parameters if k != 'scene')
    scene = dict(recorder_parameters).get('scene', '').lower() == 'true'
    recorder = ['--ros-args', *(scene_files if scene else []), '--params-file', 'config/bag.yaml']
    if experiment.realtime:
        recorder += ['--params-file', REALTIME_PARAMS]  # its CPUs
    recorder += ['-p', f'bag_record:output:={run.bag}']
    if topics:
        recorder += ['-p', f'bag_record:topics:=[{",".join(topics)}]']
        # A lockstep sim starts on its subscribers: the recorder's last. (A realtime sim starts
        # on them too, realtime.yaml's realtime_start_timeout, but its ticks then never wait:
        # holding one topic would not hold the others.)
        if '/joint_states' in topics and not experiment.realtime:
            recorder += ['-p', 'bag_record:start_topic:=/joint_states']
    for key, value in recorder_parameters:
        recorder += ['-p', f'bag_record:{key}:={value}']
    if scene:
        recorder += ['-p', f'bag_record:payload_mass:={run.case.payload_mass}']
    controller = ['--ros-args', '--params-file', 'config/robot.yaml']
    controller += ['--params-file', 'config/fuzzy_pi.yaml']
    for file in run.case.params_files:  # a tuned run: the study's file, as it is
        controller += ['--params-file', file]
    for name, setting in run.case.controller_parameters:
        controller += ['-p', f'fuzzy_pi_node:{name}:={setting}']
    sim = ['--ros-args', '--params-file', 'config/robot.yaml', '--params-file', 'config/sim.yaml']
    sim += ['-p', f'sim_node:payload_mass:={run.case.payload_mass}']
    sim += ['-p', f'sim_node:stop_after:={experiment.duration}']
    if experiment.engine is not None:
        sim += ['-p', f'sim_node:engine:={experiment.engine}']
    # the controller side and the recorder; with --view the bridge too, so it shows step 0 and
    # never stands in for a recorder that has not matched yet
    sim += ['-p', f'sim_node:lockstep_min_subscribers:={3 if experiment.view else 2}']
    ik = ['--ros-args', '--params-file', 'config/robot.yaml', '--params-file', 'config/ik.yaml']
    if experiment.realtime:
        sim += ['--params-file', REALTIME_PARAMS, '-p', 'sim_node:mode:=realtime']
        ik += [
            '--params-file',
            REALTIME_PARAMS,
            '-p',
            f'ik_node:cmd_timeout:={REALTIME_CMD_TIMEOUT}',
        ]
        both = [*ik, *controller[1:]]  # one --ros-args: each node takes its own sections
        nodes = [
            (RECORDER, 'fuzzypi_bag', 'bag_record', recorder),
            ('controllers', 'fuzzypi_control', 'arm_controllers', both),
        ]
    else:
        for file in run.case.params_files:  # its ik_node section, if any (torso_compensation)
            ik += ['--params-file', file]
        nodes = [
            (RECORDER, 'fuzzypi_bag', 'bag_record', recorder),
            ('ik', 'fuzzypi_control', 'ik_node', ik),
            ('controller', 'fuzzypi_control', 'fuzzy_pi_node', controller),
        ]
    if estimated:
        sim += ['-p', 'sim_node:torso_state:=estimator']
        estimator = ['--ros-args', '--params-file', 'config/robot.yaml']
        estimator += ['--params-file', 'config/estimator.yaml']
        estimator += ['-p', f'estimator_node:payload_mass:={run.case.payload_mass}']
        estimator += ['-p', 'estimator_node:min_subscribers:=2']  # its consumer and the recorder
        nodes.append(('estimator', 'fuzzypi_control', 'estimator_node', estimator))
    if experiment.view:
        view = ['--ros-args', *scene_files]
        view += ['-p', f'foxglove_bridge:payload_mass:={run.case.payload_mass}']
        if experiment.view_port is not None:
            view += ['-p', f'foxglove_bridge:port:={experiment.view_port}']
        nodes.append((VIEW, 'fuzzypi_viz', 'foxglove_bridge', view))
    return [*nodes, (SIM, 'fuzzypi_sim', 'sim_node', sim)]
