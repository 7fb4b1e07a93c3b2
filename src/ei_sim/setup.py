from setuptools import find_packages, setup

package_name = 'ei_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    package_data={'ei_sim': ['presets/*.toml', 'data/*', 'live/web/*']},
    include_package_data=True,
    zip_safe=False,
    maintainer='EI foraging developers',
    maintainer_email='dev@ei-foraging.invalid',
    description='pymunk foraging world, sensing, headless runner, simulator and recorder nodes, launcher, the offline experiments (sweeps, analysis, the Section V game) and the ei-forage CLI.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = ei_sim.ros.sim_node:main',
            'recorder_node = ei_sim.ros.recorder_node:main',
            'robot_container = ei_sim.ros.container:main',
            'ei-forage = ei_sim.cli.main:main',
        ],
    },
)
