"""rclpy adapters: parameters, topics, timers. The physics is in roughtrac_ros.pipeline and .model."""
