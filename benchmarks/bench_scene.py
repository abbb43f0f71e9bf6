"""The scene Foxglove draws (fuzzypi_viz), per control step, beside peers measured in the same run.

1. The transforms of every link for one step (``FrameTree.frames``: 27 joints and world ->
   pelvis) beside yourdfpy's forward kinematics of the same links (``update_cfg`` then
   ``get_transform`` of each link), the library the tests check it against.
2. The CDR of one step's ``/tf`` (28 transforms) by ``TFEncoder``, beside rosbags' serializer
   writing the same message (the bytes are the same: tests/test_foxglove_scene.py).
3. Everything the recorder does for the scene in one step (``Scene.feed`` of that step's
   ``/joint_states``, ``/torso/pose``, ``/ee/pose``, ``/ee/target``: decode, transforms, markers,
   CDR of ``/tf``, ``/viz/markers``, ``/viz/torso_pitch``) beside the codec alone: rosbags
   decoding the same four messages and encoding the same three outputs, with no computation.
   It is work the recorder does beside the lockstep chain, whose control period is 4000 us.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import yaml

from benchmarks.common import ROOT, BenchResult, median_us

STEPS = 1000
OUTPUT_TYPES = {
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/viz/markers': 'visualization_msgs/msg/MarkerArray',
    '/viz/torso_pitch': 'std_msgs/msg/Float64',
}


def _values() -> dict:
    out = {}
    for name in ('robot.yaml', 'sim.yaml', 'foxglove.yaml'):
        out |= yaml.safe_load((ROOT / 'config' / name).read_text())['/**']['ros__parameters']
    return out | {'payload_mass': 5.0}


def _build(store, typename: str, fields: dict):
    kwargs = {}
    for name, (kind, spec) in store.fielddefs[typename][1]:
        value = fields.get(name)
        kwargs[name] = _build(store, spec, value or {}) if kind.name == 'NAME' else value
    return store.types[typename](**kwargs)


def _step_inputs(store, names: list[str], q: np.ndarray, k: int) -> list[tuple[str, bytes, str]]:
    """The four input messages of control step ``k`` as (topic, CDR, type)."""
    ns = k * 4_000_000
    header = {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': 'world'}
    pose = {
        'position': {'z': 1.09, 'x': 0.0, 'y': 0.0},
        'orientation': dict(x=0.0, y=0.0, z=0.0, w=1.0),
    }
    n = len(names)
    messages = [
        ('/joint_states', 'sensor_msgs/msg/JointState', {
            'header': header, 'name': names, 'position': q, 'velocity': np.zeros(n),
            'effort': np.zeros(n)}),
        ('/torso/pose', 'geometry_msgs/msg/PoseStamped', {'header': header, 'pose': pose}),
        ('/ee/pose', 'geometry_msgs/msg/PoseStamped', {'header': header, 'pose': pose}),
        ('/ee/target', 'geometry_msgs/msg/PointStamped', {
            'header': header, 'point': {'x': 0.3, 'y': 0.0, 'z': 1.0}}),
    ]  # fmt: skip
    return [
        (topic, bytes(store.serialize_cdr(_build(store, t, f), t)), t) for topic, t, f in messages
    ]


def run() -> list[BenchResult]:
    import yourdfpy
    from fuzzypi_viz.scene import TF_TYPE, Scene, TFEncoder, serialize, type_store

    values = _values()
    scene = Scene.from_values(values)
    tree = scene.tree
    names = [j.name for j in tree.movable]
    q = np.random.default_rng(1).uniform(-0.5, 0.5, len(names))
    ours = median_us(lambda: tree.frames(names, q, (0.0, 0.0, 1.09), (0.0, 0.01, 0.0, 1.0)))
    urdf = yourdfpy.URDF.load(
        str(ROOT / values['urdf_path']),
        build_scene_graph=True,
        load_meshes=False,
        build_collision_scene_graph=False,
    )
    links = sorted(tree.links)
    cfg = dict(zip(names, q, strict=True))

    def yourdfpy_fk() -> None:
        urdf.update_cfg(cfg)
        for link in links:
            urdf.get_transform(link, 'pelvis')

    rows = [
        BenchResult(
            'scene: transforms of every link, one step',
            ours,
            'us',
            'yourdfpy FK of the same links',
            median_us(yourdfpy_fk, repeat=300),
            note=f'{len(names)} joints and world -> pelvis',
        )
    ]

    frames = tree.frames(names, q, (0.0, 0.0, 1.09), (0.0, 0.01, 0.0, 1.0))
    encoder = TFEncoder(frames.parents, frames.children)
    rows.append(
        BenchResult(
            'scene: /tf CDR of one step',
            median_us(lambda: encoder.encode(frames.translations, frames.rotations, 4_000_000)),
            'us',
            "rosbags' serializer, same message",
            median_us(lambda: serialize(scene._tf_message(frames, 4_000_000), TF_TYPE), repeat=500),
            note=f'{len(frames.parents)} transforms, bit-identical bytes',
        )
    )

    store = type_store()
    steps = [_step_inputs(store, names, q, k) for k in range(STEPS)]
    samples, outputs = [], []
    for inputs in steps:  # each step a new stamp, so each completes one step as in a run
        t0 = time.perf_counter_ns()
        for topic, data, _ in inputs:
            outputs.extend(scene.feed(topic, data))
        samples.append(time.perf_counter_ns() - t0)
    ours_step = statistics.median(samples) / 1000.0
    assert not scene.rejected, scene.rejected
    last = {d.topic: d for d in outputs if d.topic in OUTPUT_TYPES}
    encoded = [(t, store.deserialize_cdr(last[topic].data, t)) for topic, t in OUTPUT_TYPES.items()]

    def codec_only() -> None:
        for _, data, typename in steps[-1]:
            store.deserialize_cdr(data, typename)
        for typename, msg in encoded:
            store.serialize_cdr(msg, typename)

    rows.append(
        BenchResult(
            'scene: one control step in the recorder',
            ours_step,
            'us',
            'rosbags codec alone (same messages)',
            median_us(codec_only, repeat=1000),
            note='decode 4 inputs, frames, markers, encode /tf, /viz/markers, pitch: '
            f'{ours_step / 40:.1f} % of the 4 ms control period',
        )
    )
    return rows
