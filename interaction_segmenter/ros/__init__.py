"""Shared room for rclpy: joining a graph, declaring validated parameters, the bag player.

Method nodes (`<method>/node.py`) and the commands use it; the pure rooms never do. Its
submodules import rclpy (some lazily), so this package re-exports nothing: import
`interaction_segmenter.ros.graph`, `.parameters`, `.pose_input` or `.bag_player` directly.
"""

__all__ = ["bag_player", "graph", "parameters", "pose_input"]
