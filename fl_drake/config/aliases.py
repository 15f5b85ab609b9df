"""Extra keyword arguments of a frozen config: shortcuts into a sub-config and old names kept for one release."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from dataclasses import MISSING, dataclass, replace


@dataclass(frozen=True)
class Keyword:
    """One extra keyword of a config's constructor.

    Attributes
    ----------
    field : str
        The dataclass field the keyword writes to.
    apply : callable
        ``apply(current_field_value, keyword_value) -> new_field_value``.
    read : callable
        ``read(config) -> value`` for the read-only property of the same name.
    deprecated : bool
        Warn (``DeprecationWarning``) that the keyword is an old name.
    """

    field: str
    apply: Callable[[object, object], object]
    read: Callable[[object], object]
    deprecated: bool = False


def rename(new: str) -> Keyword:
    """The old name of field ``new`` (deprecated; the value goes to ``new`` unchanged)."""
    return Keyword(new, lambda _current, value: value, lambda config: getattr(config, new), deprecated=True)


def into(field: str, attribute: str, default: Callable[[], object], deprecated: bool = False) -> Keyword:
    """A shortcut that sets ``attribute`` of the sub-config in ``field`` (created with ``default()`` if None)."""

    def apply(current: object, value: object) -> object:
        return replace(default() if current is None else current, **{attribute: value})

    def read(config: object) -> object:
        sub = getattr(config, field)
        return getattr(default() if sub is None else sub, attribute)

    return Keyword(field, apply, read, deprecated)


def keyword_aliases(**keywords: Keyword) -> Callable[[type], type]:
    """Class decorator: the dataclass's ``__init__`` also takes ``keywords``; each gets a read-only property.

    ``dataclasses.replace`` keeps working (it passes field names only). A keyword given together with its field
    is applied on top of the field's value.
    """

    def decorate(cls: type) -> type:
        init = cls.__init__

        @functools.wraps(init)
        def __init__(self, *args: object, **kwargs: object) -> None:  # noqa: N807
            for name, keyword in keywords.items():
                if name not in kwargs:
                    continue
                value = kwargs.pop(name)
                if keyword.deprecated:
                    warnings.warn(f"{cls.__name__}({name}=...) is deprecated: use {keyword.field}",
                                  DeprecationWarning, stacklevel=2)
                current = kwargs.get(keyword.field, _field_default(cls, keyword.field))
                kwargs[keyword.field] = keyword.apply(current, value)
            init(self, *args, **kwargs)

        cls.__init__ = __init__
        for name, keyword in keywords.items():
            setattr(cls, name, property(keyword.read, doc=f"Shortcut for ``{keyword.field}`` (read-only)."))
        return cls

    return decorate


def _field_default(cls: type, name: str) -> object:
    field = cls.__dataclass_fields__[name]
    if field.default is not MISSING:
        return field.default
    if field.default_factory is not MISSING:
        return field.default_factory()
    return None
