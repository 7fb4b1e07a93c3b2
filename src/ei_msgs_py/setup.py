from setuptools import find_packages, setup

package_name = 'ei_msgs_py'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EI foraging developers',
    maintainer_email='dev@ei-foraging.invalid',
    description='Interface package of the EI foraging project: the records exchanged between robots and the simulator (pure dataclasses), topic names, QoS profiles, codecs to ROS 2 messages, and rosbag2-compatible MCAP I/O.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
