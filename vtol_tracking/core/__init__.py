"""numpy-only math of the paper. Nothing here imports rclpy or any *_msgs."""
