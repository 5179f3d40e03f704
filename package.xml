<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>herald_sim</name>
  <version>0.2.0</version>
  <description>Simulation of the capsize of the ro-ro ferry Herald of Free Enterprise (Zeebrugge, 6 March 1987): ship physics, ROS 2 nodes, scenario replay and bag recording.</description>
  <maintainer email="herald-sim@example.com">Herald sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- tf2_msgs is part of every ROS 2 Jazzy install but has no PyPI wheel:
       in the pip-only development venv the code must not need it. -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- The bag writer/readers rosbags, mcap and mcap-ros2-support have no
       rosdep key that we could verify; they are installed from PyPI with the
       exact versions in requirements.txt (scripts/setup.sh). -->
  <!-- Issue 11 (H-KERNEL): the compiled model kernel (numba) and the sweep's progress
       bar (tqdm). dask, distributed (the sweep's Dask backend) and pyarrow (its Parquet
       output) have no rosdep key (rosdistro rosdep/python.yaml, August 2026): they are
       installed from PyPI with the exact versions in requirements.txt. -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
