"""Without moveit_msgs (a ROS installation that lacks it) the node's modules import and the
grasp/moveit topic is simply not offered."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# A None entry in sys.modules makes ``import moveit_msgs`` raise ImportError, as it does where
# the package is not installed; everything else is the real venv.
WITHOUT_MOVEIT = """
import sys
sys.modules['moveit_msgs'] = None
import rclpy
from fingertip_grasp_ros.ros import planner_node  # noqa: F401 - imports without moveit_msgs
from fingertip_grasp_ros.ros.moveit_grasp import moveit_msgs_available
from fingertip_grasp_ros.ros.moveit_topic import TOPIC, MoveItGraspTopic
rclpy.init()
node = rclpy.create_node('without_moveit_msgs')
topic = MoveItGraspTopic(node)
print(moveit_msgs_available(), topic.available, topic.publish(['a grasp'], None),
      len(node.get_publishers_info_by_topic(TOPIC)))
node.destroy_node()
rclpy.shutdown()
"""


def test_without_moveit_msgs_the_node_runs_and_offers_no_moveit_topic():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), os.environ.get('PYTHONPATH', '')]))
    result = subprocess.run([sys.executable, '-c', WITHOUT_MOVEIT], env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ['False', 'False', '0', '0'], result.stdout
    assert 'moveit_msgs is not importable: no grasp/moveit topic' in result.stderr
