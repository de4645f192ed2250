"""Registries that own their configuration: controllers, plants and obstacle constructions.

Each registered entry carries its name, the object it makes (a controller or plant class, a
construction function), its parameter dataclass (frozen, one docstring line per field), the
config section those parameters live under, a display name for tables and figures and, for
constructions, a note on what it builds. ``blfmpc.pipeline.config`` builds the Hydra schema and
the library parameters by looping over the registries, so an entry needs no edit elsewhere.

External packages add entries through entry points, loaded the first time a registry is read
(or by `load_plugins`, which the composition root calls at start-up)::

    [project.entry-points."blfmpc.controllers"]
    go_to_goal = "my_package.control:GoToGoal"      # a module or object whose import registers it

The entry point's name must be the name the loaded code registers. A plugin that fails to load
(an exception or ``sys.exit`` at import) or registers nothing does not stop the others: its
`PluginError`, one line naming the entry point, is raised when its name is asked for
(``name in registry``, ``registry.entry(name)``), so a command that never uses it runs.

A name is registered once: a second registration of a name (a plugin taking ``modulation`` or
``mvee``) is refused (`ConfigError` naming both), since it would silently replace the entry
that configs, results ids and cached benchmark chunks name. The built-in entries are
registered before any plugin is loaded (`BUILTIN_MODULES`), so a plugin cannot take a built-in
name first.

A `Registry` is a mapping ``name -> object`` (``CONTROLLERS["proposed"]`` is the class),
so code that only looks names up is unchanged; `Registry.entry` gives the whole
`Entry`.
"""

from __future__ import annotations

import dataclasses
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

from blfmpc.errors import ConfigError

GROUPS = ("blfmpc.controllers", "blfmpc.plants", "blfmpc.constructions")

BUILTIN_MODULES = {"blfmpc.controllers": ("blfmpc.guidance.controllers", "blfmpc.guidance.cbf",
                                          "blfmpc.guidance.modulation"),
                   "blfmpc.plants": ("blfmpc.plants",),
                   "blfmpc.constructions": ("blfmpc.geometry.obstacles",)}
"""group -> the modules whose import registers its built-in entries; imported before the group's
entry points, and before any other registration of the group is accepted (by name: they sit in
the layers above this module)."""

PIPELINE_SECTIONS = frozenset({"defaults", "hydra", "vehicle", "speed", "field", "obstacle", "mpc", "sim", "metrics",
                               "escape", "experiment", "output", "proposed", "plant", "benchmark"})
"""Top-level config keys that belong to the pipeline, not to a registered entry: conf/config.yaml's
sections that no built-in entry owns, Hydra's own, and the groups of conf/ (tests/test_registry.py
holds the set to that file)."""
SECTION_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")


class PluginError(ConfigError):
    """A plugin's entry point could not be loaded or did not register what it names."""

    def __init__(self, group: str, name: str, value: str, rule: str):
        ConfigError.__init__(self, f"entry point {group}:{name}", value, rule)

    def __reduce__(self):
        group, _, name = self.key[len("entry point "):].partition(":")
        return (type(self), (group, name, self.value, self.rule))


@dataclass(frozen=True)
class Entry:
    """One registered extension.

    name: the name config and the command line use (``experiment.methods``, ``plant.name``,
    ``proposed.construction``, a benchmark arm's ``controller`` / ``construction``);
    obj: what it makes (a class, or for a construction ``(shape, R, K, sigma) -> model``);
    params_cls: its parameter dataclass (None: it takes no parameters of its own);
    section: the top-level config key its parameters live under (None: none);
    parse: ``section mapping -> params`` when the section is not a flat dataclass (e.g. the
    marine plant's nested groups); None: the generic parser (`parse_params`);
    display_name: how tables, legends and benchmark notes name it;
    notes: one sentence on what it is (the benchmark's construction notes);
    extra: kind-specific declarations (controllers: ``reads_eq11``, ``diagnostics``,
    ``text_diagnostics``, ``metrics``, ``models``; see
    ``blfmpc.guidance.controllers.register_controller``)."""

    name: str
    obj: Any
    params_cls: type | None = None
    section: str | None = None
    parse: Callable[[Mapping], Any] | None = None
    display_name: str = ""
    notes: str = ""
    extra: Mapping = field(default_factory=dict)

    def __getattr__(self, key: str):   # the kind-specific declarations read as attributes
        extra = object.__getattribute__(self, "extra")
        if key in extra:
            return extra[key]
        raise AttributeError(key)

    def params(self, section: Any, key: str | None = None):
        """This entry's validated parameters from its config section (a mapping; keys the
        dataclass has not are errors, absent keys take the dataclass defaults). ConfigError
        names ``<section>.<key>``."""
        key = key or self.section or self.name
        if self.parse is not None:
            return self.parse(section)
        if self.params_cls is None:
            return None
        return parse_params(self.params_cls, section, key)


def parse_params(cls: type, section: Any, key: str):
    """``cls(**section)`` checked key by key: the section must be a mapping of ``cls``'s field
    names, a missing field without a default is an error; ConfigErrors raised by ``cls`` are
    re-keyed under ``key``."""
    if section is None:
        section = {}
    if not isinstance(section, Mapping):
        raise ConfigError(key, section, "must be a mapping")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k in section:
        if k not in fields:
            raise ConfigError(f"{key}.{k}", section[k], f"unknown key (allowed: {', '.join(sorted(fields))})")
    for name, f in fields.items():
        if name not in section and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key}.{name}", None, "missing (the parameter has no default)")
    try:
        return cls(**section)
    except ConfigError as exc:
        sub = exc.key if exc.key and not exc.key.startswith(f"{key}.") else None
        raise ConfigError(f"{key}.{sub}" if sub else (exc.key or key), exc.value, exc.rule) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(key, dict(section), str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def defaults_of(cls: type) -> dict:
    """The dataclass's default values by field (fields without a default are left out)."""
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


def _commented_fields(cls: type) -> set[str]:
    """Field names whose line in the class body carries a ``# comment``."""
    import inspect

    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):
        return set()
    return set(re.findall(r"^\s+([A-Za-z_][A-Za-z0-9_]*)\s*:[^#\n]*#\s*\S", src, re.M))


def undocumented_fields(cls: type) -> list[str]:
    """Fields of the parameter dataclass ``cls`` without a doc: a field is documented when the
    class docstring names it (as the paper's parameter classes do), its line carries a
    ``# comment`` or its ``field(metadata={"doc": ...})`` has one; nested dataclass fields are
    checked too, as ``field.sub``."""
    doc = cls.__doc__ or ""
    if doc.startswith(f"{cls.__name__}("):   # dataclasses' generated docstring documents nothing
        doc = ""
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", doc)) | _commented_fields(cls)
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name not in words and not f.metadata.get("doc"):
            out.append(f.name)
        sub = hints.get(f.name)
        if isinstance(sub, type) and dataclasses.is_dataclass(sub):
            out.extend(f"{f.name}.{n}" for n in undocumented_fields(sub))
    return out


class Registry(Mapping):
    """``name -> obj`` of one kind of extension, with the entry points of ``group`` loaded on
    first read."""

    def __init__(self, kind: str, group: str):
        self.kind, self.group = kind, group
        self._entries: dict[str, Entry] = {}
        self._loaded = False
        self._loading = False
        self._builtins = False    # the group's built-in modules imported (`_ensure_builtins`)
        self._broken: dict[str, PluginError] = {}   # entry point name -> why it did not load

    # -- registration ------------------------------------------------------------------
    def add(self, entry: Entry) -> Entry:
        """Register ``entry``; a name already registered is refused (`ConfigError` naming both
        registrations), never replaced. A registration from outside the built-in modules first
        imports them, so it cannot take a built-in name before the built-in registers it; a
        config section must be a lower-case identifier that no other entry and no pipeline
        section (`PIPELINE_SECTIONS`) uses, or the config schema could not be built for any command."""
        if not _is_builtin(entry.obj, self.group):
            self._ensure_builtins()
            if entry.section is not None:
                _check_section(entry)
        old = self._entries.get(entry.name)
        if old is not None:
            raise ConfigError(self.kind[:-1], entry.name,
                              f"is already registered ({_origin(old.obj)}); refused for {_origin(entry.obj)}")
        self._entries[entry.name] = entry
        return entry

    def __setitem__(self, name: str, obj) -> None:   # CONSTRUCTIONS["x"] = fn: an entry with no config
        self.add(Entry(name, obj, display_name=name))

    def __delitem__(self, name: str) -> None:
        del self._entries[name]

    def snapshot(self) -> dict:
        """The entries now (restore with `restore`; tests that register names use it)."""
        return dict(self._entries)

    def restore(self, snap: Mapping) -> None:
        self._entries = dict(snap)

    # -- reading -----------------------------------------------------------------------
    def _ensure_builtins(self) -> None:
        """Import the group's built-in modules once (their imports register the built-ins)."""
        if not self._builtins:
            import importlib

            for module in BUILTIN_MODULES.get(self.group, ()):
                importlib.import_module(module)
            self._builtins = True

    def _ensure(self) -> None:
        if not self._loaded and not self._loading:
            self._loading = True
            try:
                _load_group(self)
                self._loaded = True   # not after a failure: the next read tries again and says why
            finally:
                self._loading = False

    def _check_loaded(self, name: object) -> None:
        """Raise the `PluginError` of the entry point ``name`` when it did not load."""
        if name in self._broken:
            raise self._broken[name]

    @property
    def broken(self) -> dict:
        """entry point name -> the `PluginError` of each plugin of this group that did not load."""
        self._ensure()
        return dict(self._broken)

    def entry(self, name: str) -> Entry:
        self._ensure()
        self._check_loaded(name)
        return self._entries[name]

    def entries(self) -> list[Entry]:
        self._ensure()
        return list(self._entries.values())

    def __getitem__(self, name: str):
        return self.entry(name).obj

    def __contains__(self, name: object) -> bool:
        """Whether ``name`` is registered; asking for a plugin's name whose entry point did not
        load raises its `PluginError`."""
        self._ensure()
        self._check_loaded(name)
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        self._ensure()
        return iter(list(self._entries))

    def __len__(self) -> int:
        self._ensure()
        return len(self._entries)

    def display_name(self, name: str) -> str:
        e = self._entries.get(name)
        return (e.display_name or e.name) if e is not None else name

    def __repr__(self) -> str:
        return f"Registry({self.kind}: {', '.join(self._entries)})"


_REGISTRIES: dict[str, Registry] = {}


def registry(kind: str) -> Registry:
    """The registry of ``kind`` (controllers | plants | constructions), created on first use."""
    group = f"blfmpc.{kind}"
    if group not in GROUPS:
        raise KeyError(kind)
    if group not in _REGISTRIES:
        _REGISTRIES[group] = Registry(kind, group)
    return _REGISTRIES[group]


def _entry_points(group: str):
    from importlib.metadata import entry_points

    return list(entry_points(group=group))


def plugin_sections() -> dict[str, str]:
    """config section -> entry name, for the entries with a section that did not come from the
    built-in modules (plugins, a script's registrations)."""
    out = {}
    for group in GROUPS:
        reg = registry(group.split(".", 1)[1])
        for e in reg.entries():
            if e.section and not _is_builtin(e.obj, group):
                out[e.section] = e.name
    return out


def _is_builtin(obj, group: str) -> bool:
    """``obj`` was defined in one of the group's built-in modules (or a module inside one)."""
    mod = getattr(obj, "__module__", None) or ""
    return any(mod == m or mod.startswith(m + ".") for m in BUILTIN_MODULES.get(group, ()))


def _check_section(entry: Entry) -> None:
    """Refuse a config section that would break the schema of every command (see `Registry.add`)."""
    import keyword

    sec = entry.section
    rule = None
    if not isinstance(sec, str) or not SECTION_NAME.match(sec) or keyword.iskeyword(sec):
        rule = "must be a lower-case identifier (letters, digits, _; not a Python keyword)"
    elif sec in PIPELINE_SECTIONS:
        rule = "is a section of the pipeline's own config"
    else:
        for reg in _REGISTRIES.values():
            for other in reg._entries.values():
                if other.section == sec and other.name != entry.name:
                    rule = f"is already the section of {reg.kind[:-1]} {other.name!r} ({_origin(other.obj)})"
    if rule is not None:
        raise ConfigError(f"{entry.name}: section", sec, f"{rule}; refused for {_origin(entry.obj)}")


def _origin(obj) -> str:
    """``module.qualname`` of a registered object (where a registration came from)."""
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', type(obj).__name__)}"


def _load_group(reg: Registry) -> None:
    """Import the group's built-in modules, then load each entry point; one that fails (any
    exception, or ``sys.exit`` at import) or registers nothing is remembered as broken, its
    `PluginError` raised when its name is asked for (`Registry.__contains__`, `Registry.entry`)."""
    reg._ensure_builtins()
    for ep in _entry_points(reg.group):
        try:
            ep.load()   # importing the module runs its register_* decorators
        except (Exception, SystemExit) as exc:  # noqa: BLE001 -- a broken plugin is one line naming it
            text = str(exc).strip()
            first = text.splitlines()[0] if text else ""
            reg._broken[ep.name] = PluginError(reg.group, ep.name, ep.value, f"failed to load ({type(exc).__name__}: {first})")
            continue
        if ep.name not in reg._entries:
            reg._broken[ep.name] = PluginError(reg.group, ep.name, ep.value,
                                               f"loading it registered no {reg.kind[:-1]} named {ep.name!r} "
                                               f"(registered: {', '.join(reg._entries) or 'none'})")


def load_plugins() -> None:
    """Load every plugin entry point of the three groups (idempotent); the composition root
    calls it at start-up, so the plugins' sections are in the config schema. A plugin that
    does not load is reported when its name is asked for, not here."""
    for group in GROUPS:
        registry(group.split(".", 1)[1])._ensure()
