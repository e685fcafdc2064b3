"""Name → factory registries, extendable through Python entry points; lazy package faces.

Each kind that a scenario names (resolver, speed law, secondary objective,
plant, robot) has one :class:`Registry`, owned by the module of that kind. The
package registers its own kinds there; another package adds kinds by declaring
entry points in its ``pyproject.toml``::

    [project.entry-points."mmqp.resolvers"]
    damped = "my_package.damped:make_damped"

A target is a callable (the factory) or a ``"module:attribute"`` string that is
imported only when the kind is first used, so that listing the names (to check
a scenario, to write ``--help``) imports nothing heavy. Entry points are read
once, the first time a registry is asked for its names.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import logging
import sys
from collections.abc import Callable, Iterator, Mapping
from typing import Any, Generic, NamedTuple, TypeVar, overload

from .checks import one_of
from .errors import ConfigError, MmqpError

__all__ = ["Entry", "Registry", "RegistryError", "lazy_face"]

logger = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

#: A function decorated by :meth:`Registry.register` (it is returned unchanged).
G = TypeVar("G", bound=Callable[..., Any])


class RegistryError(MmqpError):
    """A kind is registered twice, or its target cannot be imported."""


class Entry(NamedTuple):
    """One registered kind.

    Attributes:
        name: The name a scenario gives.
        target: The factory, or ``"module:attribute"`` naming it.
        doc: One line saying what the kind does (for ``--help`` and listings).
        origin: ``"mmqp"`` for the package's own kinds, else the distribution
            that declared the entry point.
    """

    name: str
    target: Callable[..., Any] | str
    doc: str
    origin: str


class Registry(Generic[F]):
    """Names of one kind and the factories that build them.

    Args:
        kind: What the names are, for messages (``"resolver"``).
        group: The entry-point group that other packages extend it through
            (``"mmqp.resolvers"``).
    """

    def __init__(self, kind: str, group: str) -> None:
        self.kind = kind
        self.group = group
        self._entries: dict[str, Entry] = {}
        self._loaded: dict[str, Callable[..., Any]] = {}
        self._plugins_read = False

    @overload
    def register(
        self, name: str, target: None = None, *, doc: str = "", origin: str = "mmqp"
    ) -> Callable[[G], G]: ...

    @overload
    def register(self, name: str, target: F, *, doc: str = "", origin: str = "mmqp") -> F: ...

    @overload
    def register(self, name: str, target: str, *, doc: str = "", origin: str = "mmqp") -> str: ...

    def register(
        self,
        name: str,
        target: Callable[..., Any] | str | None = None,
        *,
        doc: str = "",
        origin: str = "mmqp",
    ) -> Any:
        """Register ``target`` under ``name``; without a target, return a decorator.

        Args:
            name: The name (lower case, no spaces: it is typed in TOML and on the
                command line).
            target: The factory, or ``"module:attribute"``.
            doc: One line for listings; default: the first line of the factory's
                docstring.
            origin: Who registered it.

        Raises:
            RegistryError: The name is taken or malformed.
        """
        if target is None:

            def decorate(function: G) -> G:
                self._add(name, function, doc, origin)
                return function

            return decorate
        self._add(name, target, doc, origin)
        return target

    def _add(self, name: str, target: Callable[..., Any] | str, doc: str, origin: str) -> None:
        if not isinstance(name, str) or not name or any(c.isspace() or c == "," for c in name):
            raise RegistryError(
                f"{self.kind} name {name!r} is not accepted; accepted: a non-empty name "
                "without spaces or commas"
            )
        if name in self._entries:
            raise RegistryError(
                f"{self.kind} {name!r} is registered twice "
                f"(by {self._entries[name].origin} and by {origin})"
            )
        if not doc and callable(target):
            doc = (target.__doc__ or "").strip().splitlines()[0] if target.__doc__ else ""
        self._entries[name] = Entry(name, target, doc, origin)

    def _read_plugins(self) -> None:
        if self._plugins_read:
            return
        self._plugins_read = True
        for point in importlib.metadata.entry_points(group=self.group):
            dist = getattr(point, "dist", None)
            origin = getattr(dist, "name", None) or "a plugin"
            if point.name in self._entries:
                logger.warning(
                    "%s %r from %s is ignored: the name is taken by %s",
                    self.kind, point.name, origin, self._entries[point.name].origin,
                )  # fmt: skip
                continue
            self._entries[point.name] = Entry(point.name, point.value, "", origin)

    def names(self) -> tuple[str, ...]:
        """Return every registered name: the package's first, then the plugins'."""
        self._read_plugins()
        return tuple(self._entries)

    def entries(self) -> Iterator[Entry]:
        """Yield every entry, in the order of :meth:`names`."""
        self._read_plugins()
        yield from self._entries.values()

    def __contains__(self, name: object) -> bool:
        self._read_plugins()
        return name in self._entries

    def check(self, name: Any, *, field: str | None = None) -> str:
        """Return ``name`` if it is registered.

        Raises:
            ConfigError: An unknown name; the message lists the accepted ones.
        """
        if not isinstance(name, str) or name not in self:
            label = field or self.kind.replace(" ", "_")
            raise ConfigError(
                f"{label} = {name!r} is not accepted; accepted: {one_of(self.names())}"
            )
        return name

    def get(self, name: str) -> Callable[..., Any]:
        """Return the factory registered under ``name`` (importing it if named by string).

        Raises:
            ConfigError: An unknown name.
            RegistryError: The target cannot be imported.
        """
        self.check(name)
        if name not in self._loaded:
            target = self._entries[name].target
            self._loaded[name] = (
                _resolve(target, self.kind, name) if isinstance(target, str) else target
            )
        return self._loaded[name]

    def create(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Build the kind ``name``: ``get(name)(*args, **kwargs)``."""
        return self.get(name)(*args, **kwargs)

    def doc(self, name: str) -> str:
        """Return the one-line description of ``name`` (from the factory if not given)."""
        self.check(name)
        entry = self._entries[name]
        if entry.doc:
            return entry.doc
        factory = self.get(name)
        text = (factory.__doc__ or "").strip()
        return text.splitlines()[0] if text else ""

    def unregister(self, name: str) -> None:
        """Remove ``name`` (for tests that register a kind of their own)."""
        self._entries.pop(name, None)
        self._loaded.pop(name, None)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.group!r}: {', '.join(self._entries)})"


def _resolve(target: str, kind: str, name: str) -> Callable[..., Any]:
    module_name, _, attribute = target.partition(":")
    try:
        module = importlib.import_module(module_name)
        value: Any = module
        for part in attribute.split(".") if attribute else ():
            value = getattr(value, part)
    except (ImportError, AttributeError) as exc:
        raise RegistryError(
            f"{kind} {name!r}: its target {target!r} cannot be imported ({exc})"
        ) from exc
    if not callable(value):
        raise RegistryError(f"{kind} {name!r}: its target {target!r} is not callable")
    return value


def lazy_face(
    package: str, sources: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Return the ``__getattr__`` and ``__dir__`` of a package's lazy face (PEP 562).

    A family's ``__init__`` hands on the names of its modules without importing
    them: ``__getattr__, __dir__ = lazy_face(__name__, _SOURCES)``, where
    ``_SOURCES`` maps each name to the submodule that defines it; a name is
    imported from there when it is first asked for.
    """

    def attribute(name: str) -> Any:
        source = sources.get(name)
        if source is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{source}"), name)

    def names() -> list[str]:
        return sorted({*vars(sys.modules[package]), *sources})

    return attribute, names
