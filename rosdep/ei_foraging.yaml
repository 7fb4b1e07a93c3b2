# rosdep keys for the Python packages rosdistro does not list (checked against
# ros/rosdistro's rosdep/python.yaml of 2026-08-22): installed with pip, at the versions
# pyproject.toml pins.  Use:
#   echo "yaml file://$PWD/rosdep/ei_foraging.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-ei-foraging.list
#   rosdep update && rosdep install --from-paths src --ignore-src -y
python3-mcap-pip:
  debian: {pip: {packages: [mcap]}}
  ubuntu: {pip: {packages: [mcap]}}
python3-nashpy-pip:
  debian: {pip: {packages: [nashpy]}}
  ubuntu: {pip: {packages: [nashpy]}}
python3-pymunk-pip:
  debian: {pip: {packages: [pymunk]}}
  ubuntu: {pip: {packages: [pymunk]}}
python3-dask-distributed-pip:
  debian: {pip: {packages: [dask, distributed]}}
  ubuntu: {pip: {packages: [dask, distributed]}}
python3-foxglove-sdk-pip:
  debian: {pip: {packages: [foxglove-sdk]}}
  ubuntu: {pip: {packages: [foxglove-sdk]}}
