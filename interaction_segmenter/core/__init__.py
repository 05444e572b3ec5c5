"""Pure numpy / scipy algorithms: no rclpy, no rosbags. Typed and tested without ROS."""
