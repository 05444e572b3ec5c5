"""Thin rclpy nodes: parameters, subscriptions, publishing; the work is done in core/."""
