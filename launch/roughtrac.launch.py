"""Launch the roughtrac graph for an apt-installed ROS 2 Jazzy (``ros2 launch roughtrac_ros roughtrac.launch.py``).

Arguments:
  params_file   parameters for every node (default: the package's config/roughtrac.yaml)
  vehicle_file  a vehicle file (config/vehicle.yaml): a profile source per ranger track, a chain
                per driven wheel under its name and the vehicle node; empty (default): the
                single-wheel graph of four nodes
  namespace     pushed onto every node (e.g. one graph per machine)
  use_sim_time  true when replaying a bag with /clock
  managed       true: the lifecycle variants, left unconfigured for a lifecycle manager

The same plan (roughtrac_ros.graph.vehicle.node_plan) drives `roughtrac run --vehicle` and its
``--processes`` variant, so what this file starts is what the tests start.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node, PushRosNamespace

from launch import LaunchDescription

PACKAGE = "roughtrac_ros"
SINGLE = ("profile_publisher", "enveloping_filter", "tyre_response", "efficiency_estimator")


def _nodes(context, *args, **kwargs):
    from roughtrac_ros.graph.vehicle import load_vehicle, node_plan

    params_file = LaunchConfiguration("params_file").perform(context)
    vehicle_file = LaunchConfiguration("vehicle_file").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context)
    sim_time = LaunchConfiguration("use_sim_time").perform(context).lower() == "true"
    managed = LaunchConfiguration("managed").perform(context).lower() == "true"
    common = [p for p in (params_file,) if p] + [{"use_sim_time": sim_time}]
    extra = ["--managed"] if managed else []
    if vehicle_file:
        nodes = [Node(package=PACKAGE, executable=plan.executable, namespace=plan.namespace or None,
                      parameters=common + [{k: list(v) if isinstance(v, tuple) else v for k, v in plan.parameters.items()}],
                      remappings=list(plan.remappings), arguments=extra, output="screen")
                 for plan in node_plan(load_vehicle(vehicle_file))]
    else:
        nodes = [Node(package=PACKAGE, executable=name, parameters=common, arguments=extra, output="screen") for name in SINGLE]
    return [GroupAction([PushRosNamespace(namespace)] + nodes)] if namespace else nodes


def generate_launch_description():
    share = Path(get_package_share_directory(PACKAGE))
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=str(share / "config" / "roughtrac.yaml"),
                              description="parameters for every node"),
        DeclareLaunchArgument("vehicle_file", default_value="", description="a vehicle file; empty: the single-wheel graph"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace pushed onto every node"),
        DeclareLaunchArgument("use_sim_time", default_value="false", description="true when replaying a bag with /clock"),
        DeclareLaunchArgument("managed", default_value="false", description="true: lifecycle nodes, left unconfigured"),
        OpaqueFunction(function=_nodes),
    ])
