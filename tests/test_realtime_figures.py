"""How a realtime run kept up, from a bag: the sim's tick rows and the commands' publish times
chosen here, against the sim's own count (fuzzypi_sim.tick_timing) of the same events."""

from __future__ import annotations

import random
import re

import pytest
from fuzzypi_bag.msgdefs import complete_definition
from fuzzypi_bag.reader import BagReader
from fuzzypi_bag.storage import BagWriter
from fuzzypi_experiments.realtime_figures import realtime_figures
from fuzzypi_sim.config import ENGINES
from fuzzypi_sim.tick_timing import TICK_FIELDS, TickTiming
from graph import run_experiment
from rclpy.serialization import serialize_message
from std_msgs.msg import Int64MultiArray, MultiArrayDimension

MS = 1_000_000


def ticks_message(rows: list[int]) -> bytes:
    """One ``~/ticks`` message as sim_node builds it."""
    n, width = len(rows) // len(TICK_FIELDS), len(TICK_FIELDS)
    msg = Int64MultiArray(data=rows)
    msg.layout.dim = [
        MultiArrayDimension(label='tick', size=n, stride=n * width),
        MultiArrayDimension(label=','.join(TICK_FIELDS), size=width, stride=width),
    ]
    return serialize_message(msg)


def write_bag(folder, rows: list[int], commands_ns: list[int], per_message: int = 100) -> None:
    writer = BagWriter(folder)
    ticks = writer.add_topic(
        '/sim_node/ticks',
        'std_msgs/msg/Int64MultiArray',
        complete_definition('std_msgs/msg/Int64MultiArray'),
    )
    commands = writer.add_topic(
        '/arm_controller/commands',
        'std_msgs/msg/Float64MultiArray',
        complete_definition('std_msgs/msg/Float64MultiArray'),
    )
    for ns in sorted(commands_ns):
        writer.write(commands, ns, ns, b'')  # only the publish times are read
    width = len(TICK_FIELDS)
    for i in range(0, len(rows), per_message * width):
        part = rows[i : i + per_message * width]
        ns = part[-1] or part[-4]
        writer.write(ticks, ns, ns, ticks_message(part))
    writer.close()


class Run:
    """A realtime driver's events, fed to a TickTiming as the driver feeds its own: ticks every
    4 ms, each state out ``plant_ms`` after its tick; the commands taken at the next tick."""

    def __init__(self) -> None:
        self.timing = TickTiming(record=True)
        self.commands: list[int] = []
        self.t = 0
        self.applied = 0
        self.step = 0
        self.timing.published(0)

    def tick(self, answers_ms: list[float], plant_ms: float = 2.0) -> None:
        """One tick; ``answers_ms``: commands published that long after the tick started (taken
        by the next one when they precede it, else by the one after)."""
        self.step += 1
        self.timing.tick(self.step, self.t, self.applied)
        self.timing.published(self.t + round(plant_ms * MS))
        for a in sorted(answers_ms):
            self.commands.append(self.t + round(a * MS))
        self.t += 4 * MS
        for c in sorted(self.commands):
            if self.t - 4 * MS <= c < self.t:  # arrived before the next tick: taken by it
                self.timing.command(c)
                self.applied = c

    def finish(self) -> None:
        for c in sorted(self.commands):
            if c >= self.t:
                self.timing.command(c)
        self.timing.finish()


def test_the_bag_gives_the_figures_of_the_drivers_own_count(tmp_path):
    rng = random.Random(7)
    run = Run()
    for k in range(600):
        if k < 5:
            run.tick([])  # the controller not there yet
            continue
        r = rng.random()
        if r < 0.1:
            run.tick([])  # no answer
        elif r < 0.3:
            run.tick([4.0 + rng.uniform(0.1, 1.8)])  # after the next tick took its command
        else:
            run.tick([2.0 + rng.uniform(0.2, 1.9)], plant_ms=rng.uniform(1.5, 2.0))
    run.finish()
    write_bag(tmp_path / 'bag', run.timing.take_rows(), run.commands)
    f = realtime_figures(tmp_path / 'bag')
    s = run.timing.summary()
    assert f.late and f.missing  # both reasons occur
    assert (f.ticks, f.judged, f.stale) == (600, int(s['judged_ticks']), int(s['stale_ticks']))
    assert (len(f.late), len(f.missing)) == (int(s['stale_late']), int(s['stale_missing']))
    assert 590 < f.judged < 600  # from the first tick that applied a command
    for key, value in (('p50', f.latency_p50_ms), ('p99', f.latency_p99_ms)):
        assert f'{value:.2f}' == s[f'latency_{key}_ms']
    assert f'{f.latency_max_ms:.2f}' == s['latency_max_ms']
    assert f'{250 * f.rate_share:.1f}' == s['tick_rate_hz'] == '250.0'
    assert f.commands_not_recorded == 0


def test_stale_ticks_are_named_by_step_and_reason(tmp_path):
    run = Run()
    run.tick([3.0])  # 1: not judged
    run.tick([3.0])  # 2: in time
    run.tick([5.0])  # 3: in time; this state's answer lands after tick 4, before state 4
    run.tick([])  # 4: stale, late
    run.tick([3.0])  # 5: stale, missing
    run.tick([3.0])  # 6: in time
    run.finish()
    write_bag(tmp_path / 'bag', run.timing.take_rows(), run.commands)
    f = realtime_figures(tmp_path / 'bag')
    assert (f.late, f.missing, f.judged) == ((4,), (5,), 5)
    assert f.stale_steps() == 'late answer: 4; missing answer: 5'
    assert '60.0 % of 5 answered in time (stale 2: 1 late answer, 1 missing answer)' in f.summary()


def test_an_applied_command_the_bag_lacks_is_counted(tmp_path):
    run = Run()
    for _ in range(10):
        run.tick([3.0])
    run.finish()
    write_bag(tmp_path / 'bag', run.timing.take_rows(), run.commands[:5] + run.commands[6:])
    f = realtime_figures(tmp_path / 'bag')
    assert f.commands_not_recorded == 1
    assert '; 1 applied command(s) not in the bag' in f.summary()


def test_tick_rows_the_bag_lacks_are_counted(tmp_path):
    run = Run()
    for _ in range(10):
        run.tick([3.0])
    run.finish()
    rows = run.timing.take_rows()
    write_bag(tmp_path / 'bag', rows[3 * len(TICK_FIELDS) :], run.commands)  # ticks 1-3 lost
    f = realtime_figures(tmp_path / 'bag')
    assert (f.ticks, f.ticks_not_recorded) == (7, 3)
    assert f.summary().endswith("; 3 tick(s)' rows not in the bag")


def test_a_bag_without_the_tick_rows_is_refused_naming_the_topic(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic(
        '/arm_controller/commands',
        'std_msgs/msg/Float64MultiArray',
        complete_definition('std_msgs/msg/Float64MultiArray'),
    )
    writer.close()
    with pytest.raises(ValueError, match='/sim_node/ticks'):
        realtime_figures(tmp_path / 'bag')


PROGRESS = re.compile(
    r'ticks (?P<hz>[\d.]+) Hz stale=(?P<stale>\d+) of (?P<judged>\d+) \(late (?P<late>\d+), '
    r'missing (?P<missing>\d+)\) latency p50 (?P<p50>[\d.na]+) ms p99 (?P<p99>[\d.na]+) ms'
)


@pytest.mark.graph
@pytest.mark.parametrize('engine', ENGINES)
def test_run_experiment_realtime_says_how_it_kept_up_by_the_sims_own_count(tmp_path, engine):
    result = run_experiment(
        '--realtime', '--only', 'mass_fuzzy_pi', '--duration', '1.0', '--bags', str(tmp_path),
        '--engine', engine, timeout=300,
    )  # fmt: skip
    bag = tmp_path / 'realtime' / 'mass_fuzzy_pi'
    assert ('MuJoCo' in (bag / 'logs' / 'sim.log').read_text()) == (engine == 'mujoco')
    with BagReader(bag) as reader:
        counts = {name: info.count for name, info in reader.topics.items()}
    topics = {'/joint_states', '/arm_controller/commands', '/sim_node/ticks'}
    assert topics <= set(counts) <= {*topics, '/clock'}
    assert counts['/joint_states'] == 251  # steps 0 .. 250 of 1 s at 250 Hz
    # How many states the controllers answer in 1 s of wall time depends on the machine's load
    # (149 of 251 seen on a loaded 2-core machine); that the figures agree is what is tested.
    assert counts['/arm_controller/commands'] > 0
    f = realtime_figures(bag)
    assert f.ticks == 250 and f.commands_not_recorded == 0
    said = re.search(r'\[mass_fuzzy_pi\] realtime: ([^\n]*)', result.stdout)
    assert said and said.group(1) == f.summary(), result.stdout[-3000:]
    assert f'[mass_fuzzy_pi] stale ticks (steps): {f.stale_steps()}' in result.stdout
    # The sim's last progress line (at step 250, the last tick) counts the same stale ticks.
    line = PROGRESS.findall((bag / 'logs' / 'sim.log').read_text())[-1]
    assert (int(line[1]), int(line[2])) == (f.stale, f.judged), (line, f.summary())
    assert not (tmp_path / 'mass_fuzzy_pi').exists()  # realtime bags apart from the lockstep ones
