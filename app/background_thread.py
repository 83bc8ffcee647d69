"""A background thread with a stop event: the lifecycle the simulation thread and the
render loop share (start once, ask to stop, join with a bound, report whether it ended)."""
from __future__ import annotations

import threading

#: Seconds ``stop()`` waits for the thread to end by default.
JOIN_TIMEOUT = 1.0


class BackgroundThread:
    """Base of :class:`tricontact.app.sim_thread.SimThread` and :class:`tricontact.app.scene_writer.SceneWriter`.

    Subclasses implement ``_main`` (loop until ``self._stop`` is set) and may override
    ``_wake_up`` to interrupt a wait when asked to stop.
    """

    #: Thread name, shown in thread dumps and in the leaked-thread checks of the tests.
    thread_name = "tricontact-worker"

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _main(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _wake_up(self) -> None:
        """Interrupt whatever the thread waits on (nothing by default)."""

    def start(self) -> None:
        """Start the thread (once)."""
        if self._thread is not None:
            raise RuntimeError(f"{type(self).__name__} already started")
        self._thread = threading.Thread(target=self._main, name=self.thread_name, daemon=True)
        self._thread.start()

    def stop(self, timeout: float = JOIN_TIMEOUT) -> bool:
        """Ask the thread to finish and wait up to ``timeout`` s; True once it has ended."""
        self._stop.set()
        self._wake_up()
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return True

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()
