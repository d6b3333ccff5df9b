# Bore propagator on the official ROS 2 Jazzy image: a real /opt/ros/jazzy (with ros2cli and launch)
# replaces the PyPI wheels. scripts/setup.sh detects it, makes a venv with --system-site-packages for
# pybullet, rosbags, scipy and matplotlib (requirements/opt-ros.txt), and colcon-builds ros2_ws against
# /opt/ros/jazzy. Not built on the development machine (it has no Docker engine).
#   docker build -f docker/Dockerfile -t bore-propagator .
#   docker run --rm -v "$PWD/runs:/bore/runs" bore-propagator            # make run
#   docker run --rm bore-propagator make test
FROM ros:jazzy

RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-venv python3-pip cmake g++ make \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /bore
COPY . /bore
RUN scripts/setup.sh

CMD ["make", "run"]
