"""Record ROS 2 topics to rosbag2 MCAP bags and replay them, without rosbag2.

Executables (``scripts/run_node.sh fuzzypi_bag <exe>``; one-command wrappers
``scripts/record.sh`` and ``scripts/replay.sh``, parameters in ``config/bag.yaml``):

- ``bag_record``  raw subscriptions, QoS matched to the publishers, sim-time log stamps,
  zstd chunk compression, clean stop on SIGINT/SIGTERM (:mod:`fuzzypi_bag.record`).
- ``bag_play``    original timing, rate, start offset, topic selection, loop, /clock from bag
  time, ROS remapping (:mod:`fuzzypi_bag.play`).
- ``bag_info``    what ``ros2 bag info`` prints (:mod:`fuzzypi_bag.info`).
- ``bag_recover`` rebuild an indexed bag + metadata.yaml from a killed recording
  (:mod:`fuzzypi_bag.recover`).

ROS-free modules: :mod:`~fuzzypi_bag.reader` (analysis API: topics, messages, numpy arrays),
:mod:`~fuzzypi_bag.storage` (the writer), :mod:`~fuzzypi_bag.metadata`,
:mod:`~fuzzypi_bag.msgdefs` (ros2msg definitions, rosbags typestores), and the cores of the two
nodes: :mod:`~fuzzypi_bag.record_core` and :mod:`~fuzzypi_bag.play_core`.
The test-side helpers (a scripted publisher, a raw counting subscriber) are in ``tests/``:
``bag_synth.py`` and ``bag_counter.py``.
"""
