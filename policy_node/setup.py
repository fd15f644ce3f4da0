"""ament_python package policy_node: PPO for E-puck swarms and the per-robot policy node."""
from setuptools import find_packages, setup

PACKAGE = 'policy_node'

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
    description="PPO for E-puck swarms (shared actor, batched rollouts, checkpoints, evaluation) and the policy_node ROS 2 node that runs one robot's actor.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'policy_node = policy_node.policy_node:main',
            'swarm-train = policy_node.train:main',
            'swarm-eval = policy_node.evaluate:main',
        ],
    },
)
