"""The only layer that imports rclpy or message types."""
