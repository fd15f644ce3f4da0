"""ament_python package irl_trainer: deep IRL from rosbag2 bags, recorder and trainer nodes."""
from setuptools import find_packages, setup

PACKAGE = 'irl_trainer'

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
    description='Deep inverse RL from rosbag2 MCAP demonstrations: bag I/O, recorder_node, data loader, features, reward network, IRL-RL loop, trainer_node, metrics and reports.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = irl_trainer.recorder_node:main',
            'trainer_node = irl_trainer.trainer_node:main',
            'swarm-irl = irl_trainer.cli:main',
        ],
    },
)
