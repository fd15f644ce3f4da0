"""The task registry: the one place that lists the behaviours by name.

CLIs take ``choices=task_names()``, parameter, loader and description checks call
:func:`get_task`, and everything task-specific is asked of the returned :class:`Task`. A new
behaviour is one module with a Task subclass and one :func:`register` call (in
``epuck_sim.tasks`` for the built-ins, or in the user's own code before use).
"""
from __future__ import annotations

from .base import Task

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
