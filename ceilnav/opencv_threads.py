"""OpenCV's thread pool across ``fork``: the state a forked child must not inherit.

:func:`opencv_fork_safe` is installed by every entry point that starts OpenCV's
threads or runs trials on an executor (:func:`ceilnav.mission.run_mission`,
:func:`ceilnav.studies.run_trials`). It imports nothing but the standard library and
never imports OpenCV itself.
"""

from __future__ import annotations

import os
import sys

__all__ = ["opencv_fork_safe"]

_FORK_HOOK_INSTALLED = False


def opencv_fork_safe() -> None:
    """Make a ``fork`` of this process safe for OpenCV (once per process; idempotent).

    OpenCV runs its parallel loops on a pool of threads that, between loops, sleep on
    a condition variable. ``fork`` copies the process without those threads; in the
    child the condition variable still counts them as waiters, so the child's first
    ``cv2.setNumThreads`` (which tears the pool down: :func:`ceilnav.studies.process_pool`'s and
    :func:`ceilnav.studies.run_trials`' one-thread-per-worker setting, a mission's
    :func:`ceilnav.mission.one_opencv_thread`) waits for them in
    ``pthread_cond_destroy`` forever. That is the hang of a study on a user's
    ``ProcessPoolExecutor`` (Linux's default ``fork``) after a mission in the same
    process.

    This installs an :func:`os.register_at_fork` hook that, just before a fork,
    stops OpenCV's pool threads in the parent (``cv2.setNumThreads(1)``) and restores
    the parent's thread count right after it; the child starts without sleeping
    waiters. It does nothing while OpenCV is not imported, and never imports it.
    :func:`ceilnav.studies.run_trials` and :func:`ceilnav.mission.run_mission` install it.
    """
    global _FORK_HOOK_INSTALLED
    if _FORK_HOOK_INSTALLED or not hasattr(os, "register_at_fork"):
        return
    saved: list[int] = []

    def before() -> None:
        cv2 = sys.modules.get("cv2")
        if cv2 is not None and hasattr(cv2, "setNumThreads"):
            saved.append(cv2.getNumThreads())
            cv2.setNumThreads(1)

    def after_in_parent() -> None:
        cv2 = sys.modules.get("cv2")
        if saved and cv2 is not None:
            cv2.setNumThreads(saved.pop())

    def after_in_child() -> None:
        saved.clear()

    os.register_at_fork(before=before, after_in_parent=after_in_parent,
                        after_in_child=after_in_child)
    _FORK_HOOK_INSTALLED = True
