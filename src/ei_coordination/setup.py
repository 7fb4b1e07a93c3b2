from setuptools import find_packages, setup

package_name = 'ei_coordination'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    package_data={'ei_coordination': ['data/*.json']},
    include_package_data=True,
    zip_safe=False,
    maintainer='EI foraging developers',
    maintainer_email='dev@ei-foraging.invalid',
    description='Pure core of an EI robot: foraging FSM, conflict detector, coordination methods (Noise, Aggression, Repel), Effectiveness Index, stateless Q-learning and method selectors, plus the robot node that wraps them.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'robot_node = ei_coordination.ros.robot_node:main',
        ],
    },
)
