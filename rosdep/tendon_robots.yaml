# rosdep keys for the Python libraries that have no system package in rosdep's own
# lists: installed with pip (the versions requirements.txt pins). To use them:
#   echo "yaml file://$PWD/rosdep/tendon_robots.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-tendon-robots.list
#   rosdep update && rosdep install --from-paths src --ignore-src
python3-mcap-pip:
  ubuntu:
    pip:
      packages: [mcap]
  debian:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
  debian:
    pip:
      packages: [mcap-ros2-support]
python3-numba-pip:
  ubuntu:
    pip:
      packages: [numba]
  debian:
    pip:
      packages: [numba]
