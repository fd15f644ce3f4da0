"""ament_python package epuck_sim: the E-puck swarm simulator and its ROS 2 node."""
from setuptools import find_packages, setup

PACKAGE = 'epuck_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'tests']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='swarm-irl developers',
    maintainer_email='swarm-irl@example.org',
    description='2D pymunk simulator of E-puck swarms (tasks as modules: searching, navigation, foraging), batched training env, Gymnasium/PettingZoo APIs, rendering and the sim_node ROS 2 node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = epuck_sim.sim_node:main',
            'swarm-sim-demo = epuck_sim.demo:main',
        ],
    },
)
