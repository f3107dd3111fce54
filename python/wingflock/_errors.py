"""The package's exceptions; the C++ core raises them with their parts filled in."""


class ScenarioError(ValueError):
    """A scenario (file, dict or override) was rejected.

    The message is the command line's, ``file:line:column: key.path: problem``; its parts are
    attributes. ``line`` and ``column`` are 1-based, ``None`` where unknown (a default value,
    an override, a dict).
    """

    def __init__(self, message, source="", line=0, column=0, key="", problem=""):
        super().__init__(message)
        self.source = source  #: the file, or the override that gave the value
        self.file = source if line else None  #: the file, where a line in it is known
        self.line = line or None
        self.column = column or None
        self.key = key  #: dotted key path; "" for the file as a whole
        self.problem = problem  #: what is wrong, with what was expected


class NumericalError(RuntimeError):
    """A UAV's state became non-finite or left simulation.max_distance: the run cannot go on."""

    def __init__(self, message, step=0, t=0.0, uav=0, quantity=""):
        super().__init__(message)
        self.step = step  #: index k of the failing step
        self.t = t  #: its time [s]
        self.uav = uav  #: the UAV
        self.quantity = quantity  #: x, y, h, V, psi, hdot or nu


class ControllerError(RuntimeError):
    """A controller written in Python raised, or returned what is not an (n_uav, 3) array of
    finite accelerations. The message names the step; ``__cause__`` is what it raised, with
    its traceback."""
