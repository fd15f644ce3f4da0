"""The task registry: the one place that lists the behaviours by name.

CLIs take ``choices=task_names()``, parameter, loader and description checks call
:func:`get_task`, and everything task-specific is asked of the returned :class:`Task`. A new
behaviour is one module with a Task subclass and one :func:`register` call (in
``epuck_sim.tasks`` for the built-ins, or in the user's own code before use), or, for every
command at once, an entry point of an installed package (:data:`ENTRY_POINT_GROUP`).
"""
from __future__ import annotations

import logging
from importlib.metadata import entry_points

from .base import Task

#: the entry-point group through which an installed package adds its tasks: in its
#: pyproject.toml, ``[project.entry-points."swarm_irl.tasks"] mytask = "mypkg.tasks:MY_TASK"``
#: (a Task instance or a Task subclass); every command then accepts ``--task mytask``
ENTRY_POINT_GROUP = "swarm_irl.tasks"

log = logging.getLogger("epuck_sim.tasks")
_TASKS: dict[str, Task] = {}


def register(task: Task, replace: bool = False) -> Task:
    """Add a task under its name; ValueError if the name is taken (unless replace)."""
    if not isinstance(task, Task):
        raise TypeError(f"register: expected a Task instance, got {type(task).__name__}")
    if not isinstance(task.name, str) or not task.name.isidentifier():
        raise ValueError(f"register: a task name must be an identifier, got {task.name!r}")
    if task.name in _TASKS and not replace:
        raise ValueError(f"register: task {task.name!r} is already registered")
    _TASKS[task.name] = task
    return task


def unregister(name: str) -> None:
    """Remove a task (tests that register a throwaway one clean up with this)."""
    _TASKS.pop(name, None)


def task_names() -> tuple[str, ...]:
    """Names of the registered tasks, in registration order."""
    return tuple(_TASKS)


def get_task(name: str) -> Task:
    """The task called `name`; ValueError naming the registered ones otherwise."""
    try:
        return _TASKS[name]
    except (KeyError, TypeError):
        raise ValueError(f"task must be one of {task_names()}, got {name!r}") from None


def check_task(name: str) -> str:
    """`name` if it is a registered task, else ValueError naming the registered ones."""
    return get_task(name).name


def load_installed_tasks(group: str = ENTRY_POINT_GROUP) -> list[str]:
    """Register the tasks installed packages declare in the entry-point group; returns the
    names added. One that cannot be loaded, is not a Task, or takes a registered name is
    skipped with a warning that names it (the built-in tasks and the others still work)."""
    added = []
    for ep in entry_points(group=group):
        try:
            obj = ep.load()
            task = obj() if isinstance(obj, type) and issubclass(obj, Task) else obj
            register(task)
        except Exception as exc:                  # a third party's bug must not stop ours
            log.warning("task entry point %r (%s) skipped: %s: %s", ep.name, ep.value,
                        type(exc).__name__, exc)
            continue
        added.append(task.name)
    return added
