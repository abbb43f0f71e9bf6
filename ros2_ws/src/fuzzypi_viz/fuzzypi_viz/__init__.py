"""fuzzypi_viz: see the robot. The frame transforms, description and markers of a run
(``transforms``, ``scene``: ROS-free), written into bags by the recorder (``recording``) and
served live over the Foxglove WebSocket protocol (``bridge``); the layout (``layout``)."""
