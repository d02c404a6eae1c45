"""The blocks' port getters, made from their ports' names.

This module owns :func:`port_getters`, the class decorator that gives a block ``get_<name>_input_port()`` and
``get_<name>_output_port()`` for each port it lists, as Drake's C++ systems have. Each getter looks its port up
by name (``GetInputPort``/``GetOutputPort``), so a block declares each port once, and returns None where this
instance of the block has no such port (an optional port its construction left out).
"""

from collections.abc import Callable

PortEntry = str | tuple[str, str]
"""A port's name, or ``(name, note)`` where the note says when the port exists (``"three-axis gimbal only"``)."""


def _getter(kind: str, name: str, note: str) -> Callable:
    def get_port(self):
        has, get = ((self.HasInputPort, self.GetInputPort) if kind == "input"
                    else (self.HasOutputPort, self.GetOutputPort))
        return get(name) if has(name) else None

    get_port.__name__ = get_port.__qualname__ = f"get_{name}_{kind}_port"
    get_port.__doc__ = f"Returns the ``{name}`` {kind} port{f' ({note})' if note else ''}, or None where it has none."
    return get_port


def port_getters(inputs: tuple[PortEntry, ...] = (), outputs: tuple[PortEntry, ...] = ()) -> Callable[[type], type]:
    """A class decorator that adds a getter for each named input and output port (see the module's docstring),
    and ``port_getter_names``: the ``(inputs, outputs)`` names it was given.

    Args:
        inputs: the input ports' names (or ``(name, note)``).
        outputs: the output ports' names (or ``(name, note)``).
    """

    def decorate(cls: type) -> type:
        cls.port_getter_names = tuple(tuple(entry if isinstance(entry, str) else entry[0] for entry in entries)
                                      for entries in (inputs, outputs))
        for kind, entries in (("input", inputs), ("output", outputs)):
            for entry in entries:
                name, note = (entry, "") if isinstance(entry, str) else entry
                setattr(cls, f"get_{name}_{kind}_port", _getter(kind, name, note))
        return cls

    return decorate
