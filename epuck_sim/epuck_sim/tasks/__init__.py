"""Behaviours: one module per task and the registry that lists them.

``get_task("searching")`` gives the :class:`~epuck_sim.tasks.base.Task` that the simulator,
the nodes, the loader, the IRL loop and the report ask everything task-specific of. The
built-in tasks are registered here, the only lines that name them; installed packages add
theirs through the ``swarm_irl.tasks`` entry points (registry.load_installed_tasks).
"""
from __future__ import annotations

from .base import OBSERVATION_PARTS, Controller, RandomController, RewardParams, Task
from .mechanics import navigation_state, resolve_finds, wrap_angle
from .navigation import NAVIGATION, navigation_reward, navigation_reward_from_features
from .registry import ENTRY_POINT_GROUP, check_task, get_task, load_installed_tasks, register, \
    task_names, unregister
from .foraging import FORAGING
from .searching import SEARCHING, searching_reward, searching_reward_from_features

register(SEARCHING)
register(NAVIGATION)
register(FORAGING)
load_installed_tasks()          # those of installed packages (entry points "swarm_irl.tasks")

__all__ = ["OBSERVATION_PARTS", "Controller", "RandomController", "RewardParams", "Task",
           "ENTRY_POINT_GROUP", "load_installed_tasks", "check_task", "get_task", "register",
           "task_names", "unregister", "navigation_state", "resolve_finds", "wrap_angle", "navigation_reward", "navigation_reward_from_features",
           "searching_reward", "searching_reward_from_features"]

