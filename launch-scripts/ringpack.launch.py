"""ROS 2 launch file: the scripted engine-cycle publisher and the ringpack node.

    ros2 launch launch-scripts/ringpack.launch.py namespace:=/cyl3 \
        params_file:=config/hd_diesel_baseline.yaml cycles:=2 resolution_deg:=1.0

Both programs are started with ExecuteProcess (they are cargo binaries, not colcon packages);
build them first with `cargo build --release`. `bin_dir` points at them. The node gets the
ROS arguments `ros2 launch` would pass (`-r __ns:=...`, `--params-file`); the publisher exits
after its cycles and the node keeps running until the launch is stopped (Ctrl-C), when it
prints its run summary.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def generate_launch_description():
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    bin_dir = LaunchConfiguration("bin_dir")
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="/", description="node namespace"),
            DeclareLaunchArgument(
                "params_file",
                default_value=os.path.join(ROOT, "config", "hd_diesel_baseline.yaml"),
                description="ringpack parameter file (same YAML as `ringpack simulate`)",
            ),
            DeclareLaunchArgument("cycles", default_value="2"),
            DeclareLaunchArgument("resolution_deg", default_value="1.0"),
            DeclareLaunchArgument("pace", default_value="lockstep",
                                  description="realtime | fast | lockstep"),
            DeclareLaunchArgument(
                "bin_dir", default_value=os.path.join(ROOT, "target", "release")
            ),
            # DDS on 127.0.0.1 only (the node's default too).
            SetEnvironmentVariable("ROS_LOCALHOST_ONLY", "1"),
            ExecuteProcess(
                name="ringpack_node",
                cmd=[
                    PathJoinSubstitution([bin_dir, "ringpack-node"]),
                    "--ros-args",
                    "-r", ["__ns:=", namespace],
                    "--params-file", params_file,
                ],
                output="screen",
                sigterm_timeout="10",
            ),
            ExecuteProcess(
                name="engine_cycle_publisher",
                cmd=[
                    PathJoinSubstitution([bin_dir, "engine-cycle-publisher"]),
                    "--config", params_file,
                    "--cycles", LaunchConfiguration("cycles"),
                    "--resolution-deg", LaunchConfiguration("resolution_deg"),
                    "--pace", LaunchConfiguration("pace"),
                    "--ros-args",
                    "-r", ["__ns:=", namespace],
                ],
                output="screen",
            ),
        ]
    )
