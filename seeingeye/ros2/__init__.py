"""ROS 2 for a mission: its topics as standard ROS 2 messages (`topics`), a rosbag2 export of
a recording (`bag`), and a live bridge in rmw_zenoh's wire format (`rmw`, `bridge`)."""
