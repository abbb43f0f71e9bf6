"""Record ROS 2 topics to rosbag2 MCAP bags and replay them, without rosbag2."""
