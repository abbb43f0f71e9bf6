"""replay_check: a recorded run recomputed by today's code, the regression net of every refactor."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys

import pytest
from fuzzypi_bag.reader import BagReader
from fuzzypi_experiments.replay_check import OUTPUTS
from fuzzypi_experiments.replay_check import main as replay_check_main
from graph import ROOT, RUN_NODE, run_experiment

REFERENCE = ROOT / 'tests' / 'data' / 'reference_run'


def replay_check(*args: str) -> subprocess.CompletedProcess:
    """The console script ``replay_check ARGS``, run in this process (its ``main``): exit code,
    stdout and stderr, as the command gives them."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = replay_check_main(list(map(str, args)))
        except SystemExit as exc:  # argparse's refusal
            code = exc.code if isinstance(exc.code, int) else 2
    return subprocess.CompletedProcess(
        ['replay_check', *args], code, out.getvalue(), err.getvalue()
    )


def test_the_committed_reference_run_replays_within_tolerance():
    """The reference was recorded on another CPU, so its last bits may differ here: the default
    comparison allows 1e-12 (absolute and relative) and says whether it was bit-identical."""
    with BagReader(REFERENCE) as bag:
        counts = {t: info.count for t, info in bag.topics.items()}
    assert counts['/joint_states'] == counts['/arm_controller/commands'] == 501
    result = replay_check(REFERENCE)
    assert result.returncode == 0, result.stdout + result.stderr
    first = result.stdout.splitlines()[0]
    assert first == 'replay_check: identical' or first.startswith(
        'replay_check: the same within atol 1e-12, rtol 1e-12 (not bit-identical: largest '
    ), first
    for topic in OUTPUTS:
        assert f'{topic}: 501 recorded, 501 computed, 0 differ' in result.stdout


def _perturbed_copy(folder, relative: float) -> None:
    """The reference run with every float of its recorded commands and end-effector poses
    scaled by (1 + relative), as another CPU's last bits (or a real change) would move them."""
    from fuzzypi_bag.storage import BagWriter

    writer = BagWriter(folder)
    with BagReader(REFERENCE) as reference:
        store = reference.typestore
        channels = {
            t.name: writer.add_topic(t.name, t.msgtype, t.definition, t.type_hash, t.qos_profiles)
            for t in reference.topics.values()
        }
        for m in reference.raw(list(channels)):
            data = m.data
            if m.topic in ('/arm_controller/commands', '/ee/pose'):
                msgtype = reference.topics[m.topic].msgtype
                msg = store.deserialize_cdr(data, msgtype)
                if m.topic == '/ee/pose':
                    p = msg.pose.position
                    p.x, p.y, p.z = (v * (1.0 + relative) for v in (p.x, p.y, p.z))
                else:
                    msg.data = msg.data * (1.0 + relative)
                data = store.serialize_cdr(msg, msgtype)
            writer.write(channels[m.topic], m.log_time, m.publish_time, data)
    writer.close()


def test_the_tolerance_passes_last_bits_and_fails_a_real_change(tmp_path):
    """1e-14 relative (what another CPU's kernels give) passes by default and fails --exact;
    1e-6 relative fails by default, naming the topic, its first message and the field."""
    _perturbed_copy(tmp_path / 'bits', 1e-14)
    bits = replay_check(tmp_path / 'bits')
    assert bits.returncode == 0, bits.stdout + bits.stderr
    assert '(not bit-identical: largest difference' in bits.stdout.splitlines()[0]
    assert '/arm_controller/commands: 501 recorded, 501 computed, 0 differ, ' in bits.stdout
    exact = replay_check(tmp_path / 'bits', '--exact')
    assert exact.returncode == 1, exact.stdout + exact.stderr
    assert 'replay_check: DIFFERENT - first at step stamp 0 ns' in exact.stdout
    _perturbed_copy(tmp_path / 'change', 1e-6)
    change = replay_check(tmp_path / 'change')
    assert change.returncode == 1, change.stdout + change.stderr
    first = change.stdout.splitlines()[0]
    assert 'DIFFERENT - first at step stamp 0 ns (/ee/pose message #0), field pose.position' in (
        first
    ), first
    assert '/fuzzy_pi/state: 501 recorded, 501 computed, 0 differ' in change.stdout
    looser = replay_check(tmp_path / 'change', '--rtol', '1e-5')
    assert looser.returncode == 0, looser.stdout + looser.stderr


def _simd_found(env: dict[str, str]) -> list[str]:
    probe = subprocess.run(
        [sys.executable, '-c', _SIMD_PROBE], capture_output=True, text=True, env=env, timeout=60
    )
    assert probe.returncode == 0, probe.stderr
    return json.loads(probe.stdout)


_SIMD_PROBE = (
    'import json, numpy; '
    "print(json.dumps(numpy.show_config(mode='dicts')['SIMD Extensions'].get('found', [])))"
)


@pytest.mark.graph  # numpy started afresh with other kernels
def test_the_reference_replays_with_numpy_on_another_simd_target():
    """Numpy's dispatched SIMD kernels switched off (its baseline only, as on an older CPU): the
    reference still replays within the default tolerance. OPENBLAS_CORETYPE is left alone: some
    machines set it where older OpenBLAS builds compute wrong results."""
    found = _simd_found(dict(os.environ))
    if not found:
        pytest.skip("this CPU runs none of numpy's dispatched SIMD targets: nothing to switch off")
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=' '.join(found))
    assert _simd_found(env) == []  # numpy really runs its baseline kernels in that environment
    result = subprocess.run(
        [str(RUN_NODE), 'fuzzypi_experiments', 'replay_check', str(REFERENCE)],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    for topic in OUTPUTS:
        assert f'{topic}: 501 recorded, 501 computed, 0 differ' in result.stdout


def test_bad_tolerances_are_refused():
    result = replay_check(REFERENCE, '--atol', '-1')
    assert result.returncode == 2 and '--atol and --rtol must be >= 0' in result.stderr


def test_a_changed_controller_gain_is_found_at_its_first_step():
    # Y's gains are free in fuzzy_pi mode (X and Z's are the rules' ZO centre).
    result = replay_check(REFERENCE, '-p', 'fuzzy_pi_node:kp:=[1.0, 1.5, 1.0]')
    assert result.returncode == 1, result.stdout + result.stderr
    first = result.stdout.splitlines()[0]
    # Step 0 has zero error, so its command is the same; its state already shows the new gain.
    assert first.startswith('replay_check: DIFFERENT - first at step stamp 0 ns'), first
    assert '/fuzzy_pi/state message #0), field axes[1].kp: recorded 1.0, computed 1.5' in first
    assert '/fuzzy_pi/cmd_vel: 501 recorded, 501 computed, 500 differ' in result.stdout
    assert 'largest difference' in result.stdout


def test_a_changed_ik_parameter_shows_in_the_joint_commands_only():
    result = replay_check(REFERENCE, '-p', 'ik_node:jla_gain:=0.5')
    assert result.returncode == 1, result.stdout + result.stderr
    assert '/arm_controller/commands message #0), field data[' in result.stdout
    assert '/fuzzy_pi/state: 501 recorded, 501 computed, 0 differ' in result.stdout


@pytest.mark.parametrize(
    ('args', 'needle'),
    [
        (['-p', 'fuzzy_pi_node:no_such:=1'], "recorded parameters have no 'no_such'"),
        (['-p', 'sim_node:payload_mass:=1'], 'expected NODE:NAME:=VALUE'),
        (['-p', 'fuzzy_pi_node:kp:=[2.0, 1.0, 1.0]'], 'kp[0]: 2.0 differs from the ZO singleton'),
    ],
)
def test_an_unusable_request_exits_2_naming_the_cause(args, needle):
    result = replay_check(REFERENCE, *args)
    assert result.returncode == 2 and needle in result.stderr, result.stdout + result.stderr


def test_a_bag_without_the_recorded_parameters_cannot_be_replayed(tmp_path):
    from fuzzypi_bag.storage import BagWriter

    bag = tmp_path / 'plain'  # the reference run less its effective parameters
    writer = BagWriter(bag)
    with BagReader(REFERENCE) as reference:
        channels = {
            t.name: writer.add_topic(t.name, t.msgtype, t.definition, t.type_hash, t.qos_profiles)
            for t in reference.topics.values()
            if not t.name.endswith('/effective_parameters')
        }
        for m in reference.raw(list(channels)):
            writer.write(channels[m.topic], m.log_time, m.publish_time, m.data)
    writer.close()
    result = replay_check(bag)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'cannot replay without' in result.stderr and 'effective_parameters' in result.stderr


def test_a_copied_bag_replays_the_same(tmp_path):
    copy = tmp_path / 'copy'
    shutil.copytree(REFERENCE, copy)
    assert replay_check(copy).returncode == 0


@pytest.mark.graph
@pytest.mark.slow
def test_a_run_with_the_torso_compensation_replays_identically(tmp_path):
    """A short graph run whose IK cancels the torso's motion (ik_node torso_compensation, from a
    tuned file's ik_node section, as a study exports it) replays from its bag, /torso/twist
    included; without the compensation its joint commands differ."""
    import yaml

    tuned = tmp_path / 'comp.yaml'
    tuned.write_text(
        yaml.safe_dump(
            {
                'fuzzy_pi_node': {'ros__parameters': {'mode': 'pi', 'feedforward': True}},
                'ik_node': {'ros__parameters': {'torso_compensation': True}},
            }
        )
    )
    experiment = yaml.safe_load((ROOT / 'tests/data/reference_experiment.yaml').read_text())
    experiment.update(duration=1.0, metric_start=0.5, controllers={}, tuned={'comp': str(tuned)})
    experiment['record_topics'].append('/torso/twist')
    (tmp_path / 'experiment.yaml').write_text(yaml.safe_dump(experiment))
    run_experiment(
        *('--no-analysis', '--no-estimator', '--bags', str(tmp_path / 'bags')),
        *('--experiment', str(tmp_path / 'experiment.yaml'), '--tuned-as-graph'),
        timeout=300,
    )
    bag = tmp_path / 'bags' / 'mass_comp'
    with BagReader(bag) as reader:
        text = next(reader.raw(['/ik_node/effective_parameters'])).data
        doc = reader.typestore.deserialize_cdr(text, 'std_msgs/msg/String').data
        assert yaml.safe_load(doc)['parameters']['torso_compensation'] is True
        assert reader.topics['/torso/twist'].count == 251
    result = replay_check(bag, '--exact')  # recorded on this machine: bit for bit
    assert result.returncode == 0, result.stdout + result.stderr
    assert '/arm_controller/commands: 251 recorded, 251 computed, 0 differ' in result.stdout
    changed = replay_check(bag, '-p', 'ik_node:torso_compensation:=false')
    assert changed.returncode == 1, changed.stdout + changed.stderr
    first = changed.stdout.splitlines()[0]
    assert '(/arm_controller/commands message #' in first and 'field data[' in first, first


def _bag_with_parameters_at(folder, parameter_ms: dict[str, float]) -> None:
    """A bag of joint states from 10 ms on and each effective-parameters topic once, at the
    time given (ms of log time)."""
    from fuzzypi_bag.msgdefs import complete_definition
    from fuzzypi_bag.storage import BagWriter

    writer = BagWriter(folder)
    joints = writer.add_topic(
        '/joint_states',
        'sensor_msgs/msg/JointState',
        complete_definition('sensor_msgs/msg/JointState'),
    )
    events = [(10.0 + 4 * k, joints) for k in range(3)]
    for topic, ms in parameter_ms.items():
        channel = writer.add_topic(
            topic, 'std_msgs/msg/String', complete_definition('std_msgs/msg/String')
        )
        events.append((ms, channel))
    for ms, channel in sorted(events, key=lambda e: e[0]):
        writer.write(channel, round(ms * 1e6), round(ms * 1e6), b'')
    writer.close()


def test_effective_parameters_recorded_after_the_first_joint_state_are_named(tmp_path):
    """What run_experiment records again (a recorder that matched a latched publisher late)."""
    from fuzzypi_experiments.replay_check import EFFECTIVE, parameters_recorded_late

    ik, controller = EFFECTIVE['ik_node'], EFFECTIVE['fuzzy_pi_node']
    _bag_with_parameters_at(tmp_path / 'on_time', {ik: 1.0, controller: 10.0})
    assert parameters_recorded_late(tmp_path / 'on_time') == []
    _bag_with_parameters_at(tmp_path / 'late', {ik: 1.0, controller: 14.0})
    assert parameters_recorded_late(tmp_path / 'late') == [controller]
    _bag_with_parameters_at(tmp_path / 'without', {ik: 20.0})  # no controller's: not this check's
    assert parameters_recorded_late(tmp_path / 'without') == []
