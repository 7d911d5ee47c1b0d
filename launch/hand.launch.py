"""ROS 2 launch file (full ROS install): the Fig. 4.6 hand tree, one node per primitive level.

    ros2 launch grasp_control hand.launch.py [params:=<file>] [mode:=lockstep|realtime]

Starts the same processes as ``bringup params/hand_fig4_6.yaml`` (which works without the
launch system). The simulator starts last so that the tree is waiting for it.
"""
import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    params = LaunchConfiguration("params").perform(context)
    mode = LaunchConfiguration("mode").perform(context)
    with open(params) as f:
        procs = yaml.safe_load(f)["bringup"]["ros__parameters"]["processes"]
    out = []
    for entry in procs:
        exe, name = entry.split(":")
        out.append(Node(package="grasp_control", executable=exe, name=name, output="screen",
                        parameters=[params, {"mode": mode}]))
    return out


def generate_launch_description():
    share = get_package_share_directory("grasp_control")
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=os.path.join(share, "params", "hand_fig4_6.yaml")),
        DeclareLaunchArgument("mode", default_value="realtime"),
        OpaqueFunction(function=_nodes),
    ])
