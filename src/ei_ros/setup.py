from setuptools import find_packages, setup

package_name = 'ei_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    package_data={'ei_ros': ['*.xml']},
    include_package_data=True,
    zip_safe=False,
    maintainer='EI foraging developers',
    maintainer_email='dev@ei-foraging.invalid',
    description='The ROS 2 plumbing every process of the EI foraging graph shares: one process\'s lifecycle (signals, init, spin, ordered teardown), a run\'s DDS isolation and shared-memory hygiene, and taps on a node\'s messages.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
