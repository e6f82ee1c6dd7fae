"""Just enough of protobuf's Python message behaviour for the fake's messages (this fake's own).

A Message declares FIELDS: name -> a scalar kind (UINT32, FLOAT, STRING), a Message class (a
sub-message, created with its parent) or Repeated(Message class). As with protobuf: scalars are
type-checked on assignment, sub-messages and repeated fields cannot be assigned, unknown names
raise AttributeError, and `add()` appends to a repeated field.
"""

from __future__ import annotations

import numbers


class Scalar:
    def __init__(self, name: str, default, check):
        self.name, self.default, self._check = name, default, check

    def coerce(self, field: str, value):
        if not self._check(value):
            raise TypeError(f"{value!r} has type {type(value).__name__}, but expected {self.name} for field {field}")
        return type(self.default)(value)


def _uint32(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool) and 0 <= int(value) < 2 ** 32


UINT32 = Scalar("uint32", 0, _uint32)
FLOAT = Scalar("float", 0.0, lambda value: isinstance(value, numbers.Real) and not isinstance(value, bool))
STRING = Scalar("string", "", lambda value: isinstance(value, str))


class Repeated:
    def __init__(self, message_type):
        self.message_type = message_type


class RepeatedComposite:
    def __init__(self, message_type):
        self._type, self._items = message_type, []

    def add(self):
        item = self._type()
        self._items.append(item)
        return item

    def __getitem__(self, index):
        return self._items[index]

    def __len__(self):
        return len(self._items)

    def __iter__(self):
        return iter(self._items)


class Message:
    FIELDS: dict = {}

    def __init__(self):
        for name, kind in self.FIELDS.items():
            if isinstance(kind, Scalar):
                value = kind.default
            elif isinstance(kind, Repeated):
                value = RepeatedComposite(kind.message_type)
            else:
                value = kind()
            object.__setattr__(self, name, value)

    def __setattr__(self, name, value):
        kind = self.FIELDS.get(name)
        if kind is None:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}")
        if not isinstance(kind, Scalar):
            raise AttributeError(f"Assignment not allowed to field {name!r} in protocol message object")
        object.__setattr__(self, name, kind.coerce(name, value))

    def to_dict(self) -> dict:
        """A copy of the contents (what was sent, whatever the caller does with the message after)."""
        out = {}
        for name, kind in self.FIELDS.items():
            value = getattr(self, name)
            if isinstance(kind, Scalar):
                out[name] = value
            elif isinstance(kind, Repeated):
                out[name] = [item.to_dict() for item in value]
            else:
                out[name] = value.to_dict()
        return out
