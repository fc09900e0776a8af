"""Parser for the subset of the official ROS 2 YAML launch format (launch_yaml + launch_ros) that exo-stack uses.

No rclpy, no ``launch`` package (neither is on PyPI): a launch file is turned into a list of :class:`NodeSpec`, each
the command line of one installed executable, exactly what ``ros2 launch`` would run on a stock install::

    <prefix>/lib/<pkg>/<exec> [args...] --ros-args [ros_args...] -r __node:=<name> -r __ns:=<ns>
        --params-file <from-file> ... --params-file <inline params as a temporary file> -r <from>:=<to> ...

Supported entities (top level and inside ``group``)::

    - arg:     {name, default, description, choices: [{value}]}
    - let:     {name, value}
    - node:    {pkg, exec, name, namespace, exec_name, param, remap, args, ros_args, output, respawn (false),
                on_exit (shutdown: the node is required), sigterm_timeout, sigkill_timeout, env, cwd, if, unless}
    - include: {file, arg: [{name, value}], if, unless}
    - group:   {launch: [...], scoped, if, unless}
    - push-ros-namespace: {namespace}     (also push_ros_namespace)
    - set_env: {name, value}              (also set-env)

``param`` entries are ``{name, value}``, ``{name, param: [...]}`` (nested names) or ``{from: file}``; as in
launch_ros, the files come first and all inline values after them, in one temporary params file for ``/**``.
``required`` is not a ros2 launch key (ros2 launch rejects it); ``on_exit: shutdown`` is its documented equivalent.

Substitutions: ``$(var x)``, ``$(env X)``, ``$(env X default)``, ``$(optenv X [default])``,
``$(find-pkg-share pkg)``, ``$(find-pkg-prefix pkg)``, ``$(dirname)``, ``$(filename)``, ``$(anon name)``; they nest.
Unknown entities, keys or substitutions raise :class:`LaunchFileError` naming the file, the entry and the key.
"""

from __future__ import annotations

import os
import shlex
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import yaml

Resolver = Callable[[str, str], Path]
ShareFinder = Callable[[str], Path]


class LaunchFileError(ValueError):
    """A launch file (or a launch argument) that cannot be run; the message names file, entry and key."""


@dataclass(frozen=True, slots=True)
class LaunchArg:
    """A declared launch argument (``- arg:``)."""

    name: str
    default: str | None
    description: str
    choices: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class NodeSpec:
    """One process to start: the full command line, its display name and the extra environment it needs."""

    name: str
    cmd: list[str]
    env: dict[str, str]
    required: bool = False          # on_exit: shutdown
    output: str = "screen"          # screen | log | both
    sigterm_timeout: float = 5.0    # s after SIGINT before SIGTERM
    sigkill_timeout: float = 5.0    # s after SIGTERM before SIGKILL
    cwd: str | None = None
    origin: str = ""                # "<file>: launch[3] node" for messages


@dataclass
class LaunchPlan:
    """Everything a launch file asks for. Call :meth:`cleanup` to remove the temporary params files."""

    nodes: list[NodeSpec]
    args: dict[str, LaunchArg]
    configuration: dict[str, str]
    tmpdir: Path | None = None
    files: list[Path] = field(default_factory=list)

    def cleanup(self) -> None:
        if self.tmpdir is not None and self.tmpdir.exists():
            for p in self.tmpdir.iterdir():
                p.unlink(missing_ok=True)
            self.tmpdir.rmdir()
        self.tmpdir = None


def default_share_finder(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError as exc:
        raise FileNotFoundError(f"package '{package}' is not installed (did you build and source ros_ws?)") from exc


def default_prefix_finder(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise FileNotFoundError(f"package '{package}' is not installed (did you build and source ros_ws?)") from exc


def default_resolver(package: str, executable: str) -> Path:
    from .procs import installed_executable

    return installed_executable(package, executable)


# --------------------------------------------------------------------------------------------------------------
# keys per entity (what ros2 launch accepts; keys it accepts that this runner cannot honour are listed apart)
_NODE_KEYS = {"pkg", "exec", "name", "namespace", "exec_name", "param", "remap", "args", "ros_args", "output",
              "respawn", "on_exit", "sigterm_timeout", "sigkill_timeout", "env", "cwd", "if", "unless"}
_NODE_UNSUPPORTED = {"launch-prefix", "shell", "emulate_tty", "respawn_delay", "respawn_max_retries"}
_ENTITY_KEYS = {
    "arg": {"name", "default", "description", "choices", "if", "unless"},
    "let": {"name", "value", "if", "unless"},
    "include": {"file", "arg", "if", "unless"},
    "group": {"launch", "scoped", "forwarding", "if", "unless"},
    "push-ros-namespace": {"namespace", "if", "unless"},
    "push_ros_namespace": {"namespace", "if", "unless"},
    "set_env": {"name", "value", "if", "unless"},
    "set-env": {"name", "value", "if", "unless"},
}
SUBSTITUTIONS = ("var", "env", "optenv", "find-pkg-share", "find-pkg-prefix", "dirname", "filename", "anon")


@dataclass
class _Scope:
    config: dict[str, str]
    namespace: str
    env: dict[str, str]

    def child(self) -> "_Scope":
        return _Scope(dict(self.config), self.namespace, dict(self.env))


class _Parser:
    def __init__(self, resolver: Resolver, share_finder: ShareFinder, prefix_finder: ShareFinder,
                 params_dir: Path | None) -> None:
        self.resolver = resolver
        self.share_finder = share_finder
        self.prefix_finder = prefix_finder
        self.params_dir = params_dir
        self.tmpdir: Path | None = None
        self.nodes: list[NodeSpec] = []
        self.args: dict[str, LaunchArg] = {}
        self.files: list[Path] = []
        self.stack: list[Path] = []
        self.anon: dict[str, str] = {}
        self.counter = 0

    # ---------------------------------------------------------------- substitutions
    def subst(self, value: Any, ctx: "_Ctx") -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if value is None:
            return ""
        text = str(value)
        out: list[str] = []
        i = 0
        while i < len(text):
            if text.startswith("$(", i):
                val, i = self._sub(text, i + 2, ctx)
                out.append(val)
            else:
                out.append(text[i])
                i += 1
        return "".join(out)

    def _sub(self, text: str, i: int, ctx: "_Ctx") -> tuple[str, int]:
        j = i
        while j < len(text) and (text[j].isalnum() or text[j] in "-_"):
            j += 1
        name = text[i:j]
        args: list[str] = []
        cur: list[str] = []
        have = False
        while True:
            if j >= len(text):
                raise ctx.error(f"unterminated substitution '$({name}' in {text!r}")
            c = text[j]
            if c == ")":
                if have:
                    args.append("".join(cur))
                j += 1
                break
            if c.isspace():
                if have:
                    args.append("".join(cur))
                    cur, have = [], False
                j += 1
            elif c in "'\"":
                end = text.find(c, j + 1)
                if end < 0:
                    raise ctx.error(f"unterminated quote in substitution '$({name} ...' in {text!r}")
                cur.append(self.subst(text[j + 1:end], ctx))
                have = True
                j = end + 1
            elif text.startswith("$(", j):
                val, j = self._sub(text, j + 2, ctx)
                cur.append(val)
                have = True
            else:
                cur.append(c)
                have = True
                j += 1
        return self._apply(name, args, ctx), j

    def _apply(self, name: str, args: list[str], ctx: "_Ctx") -> str:
        def nargs(lo: int, hi: int) -> None:
            if not lo <= len(args) <= hi:
                want = str(lo) if lo == hi else f"{lo}..{hi}"
                raise ctx.error(f"substitution '$({name} ...)' takes {want} argument(s), got {len(args)}")

        if name == "var":
            nargs(1, 1)
            if args[0] not in ctx.scope.config:
                raise ctx.error(f"launch argument '{args[0]}' has no value (not declared, no default, "
                                f"not given as {args[0]}:=value)")
            return ctx.scope.config[args[0]]
        if name in ("env", "optenv"):
            nargs(1, 2)
            env = {**os.environ, **ctx.scope.env}
            if args[0] in env:
                return env[args[0]]
            if len(args) == 2:
                return args[1]
            if name == "optenv":
                return ""
            raise ctx.error(f"environment variable '{args[0]}' is not set (use $(env {args[0]} default))")
        if name in ("find-pkg-share", "find-pkg-prefix"):
            nargs(1, 1)
            finder = self.share_finder if name == "find-pkg-share" else self.prefix_finder
            try:
                return str(finder(args[0]))
            except FileNotFoundError as exc:
                raise ctx.error(str(exc)) from None
        if name == "dirname":
            nargs(0, 0)
            return str(ctx.file.parent)
        if name == "filename":
            nargs(0, 0)
            return str(ctx.file)
        if name == "anon":
            nargs(1, 1)
            if args[0] not in self.anon:
                self.anon[args[0]] = f"{args[0]}_{os.getpid()}_{uuid.uuid4().hex[:8]}"
            return self.anon[args[0]]
        raise ctx.error(f"unknown substitution '$({name} ...)' (supported: {', '.join(SUBSTITUTIONS)})")

    # ---------------------------------------------------------------- entities
    def parse_file(self, path: Path, scope: _Scope, where: str = "") -> None:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise LaunchFileError(f"{where}cannot read launch file {path}: {exc.strerror}") from None
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise LaunchFileError(f"{path}: not valid YAML{at}: {problem}") from None
        if not isinstance(doc, dict) or set(doc) != {"launch"} or not isinstance(doc["launch"], list):
            keys = sorted(doc) if isinstance(doc, dict) else type(doc).__name__
            raise LaunchFileError(f"{path}: a launch file is a mapping with the single key 'launch' holding a list "
                                  f"of entities (got {keys})")
        self.files.append(path)
        self.stack.append(path.resolve())
        try:
            self.parse_list(doc["launch"], scope, path, "launch")
        finally:
            self.stack.pop()

    def parse_list(self, entries: list, scope: _Scope, file: Path, where: str) -> None:
        for i, entry in enumerate(entries):
            loc = f"{where}[{i}]"
            if not isinstance(entry, dict) or len(entry) != 1:
                raise LaunchFileError(f"{file}: {loc}: each entry is a mapping with one key (arg, let, node, "
                                      f"include, group, ...), got {entry!r}")
            (kind, body), = entry.items()
            ctx = _Ctx(file, f"{loc} {kind}", scope)
            if body is None:
                body = {}
            if not isinstance(body, dict):
                raise ctx.error(f"the body of '{kind}' must be a mapping, got {body!r}")
            if kind == "node":
                allowed = _NODE_KEYS
            elif kind in _ENTITY_KEYS:
                allowed = _ENTITY_KEYS[kind]
            else:
                raise ctx.error(f"unknown entity '{kind}' (supported: arg, let, node, include, group, "
                                f"push-ros-namespace, set_env)")
            for key in body:
                if kind == "node" and key in _NODE_UNSUPPORTED:
                    raise ctx.error(f"key '{key}' is valid for ros2 launch but not supported by this runner")
                if key not in allowed:
                    raise ctx.error(f"unknown key '{key}' (allowed: {', '.join(sorted(allowed))})")
            if not self._condition(body, ctx):
                continue
            getattr(self, "_e_" + kind.replace("-", "_"))(body, ctx)

    def _condition(self, body: dict, ctx: "_Ctx") -> bool:
        ok = True
        for key, want in (("if", True), ("unless", False)):
            if key in body:
                text = self.subst(body[key], ctx).strip().lower()
                if text not in ("true", "false", "1", "0"):
                    raise ctx.error(f"key '{key}': condition must be true/false/1/0, got {text!r}")
                ok = ok and ((text in ("true", "1")) == want)
        return ok

    def _req(self, body: dict, key: str, ctx: "_Ctx") -> str:
        if key not in body or body[key] is None:
            raise ctx.error(f"missing required key '{key}'")
        return self.subst(body[key], ctx)

    def _e_arg(self, body: dict, ctx: "_Ctx") -> None:
        name = self._req(body, "name", ctx)
        default = None if body.get("default") is None else self.subst(body["default"], ctx)
        choices: tuple[str, ...] = ()
        if "choices" in body:
            raw = body["choices"]
            if not isinstance(raw, list) or not all(isinstance(c, dict) and set(c) == {"value"} for c in raw):
                raise ctx.error("key 'choices' must be a list of {value: ...}")
            choices = tuple(self.subst(c["value"], ctx) for c in raw)
        self.args.setdefault(name, LaunchArg(name, default, str(body.get("description", "")), choices))
        if name not in ctx.scope.config:
            if default is None:
                raise ctx.error(f"launch argument '{name}' is required (no default): pass {name}:=value")
            ctx.scope.config[name] = default
        if choices and ctx.scope.config[name] not in choices:
            raise ctx.error(f"launch argument '{name}' = {ctx.scope.config[name]!r}: must be one of "
                            f"{', '.join(choices)}")

    def _e_let(self, body: dict, ctx: "_Ctx") -> None:
        ctx.scope.config[self._req(body, "name", ctx)] = self._req(body, "value", ctx)

    def _e_set_env(self, body: dict, ctx: "_Ctx") -> None:
        ctx.scope.env[self._req(body, "name", ctx)] = self._req(body, "value", ctx)

    def _e_push_ros_namespace(self, body: dict, ctx: "_Ctx") -> None:
        ns = self._req(body, "namespace", ctx).strip("/")
        if ns:
            ctx.scope.namespace = _join_ns(ctx.scope.namespace, ns)

    def _e_group(self, body: dict, ctx: "_Ctx") -> None:
        children = body.get("launch", [])
        if not isinstance(children, list):
            raise ctx.error("key 'launch' must be a list of entities")
        scoped = self._bool(body.get("scoped", True), "scoped", ctx)
        self.parse_list(children, ctx.scope.child() if scoped else ctx.scope, ctx.file, ctx.where + ".launch")

    def _e_include(self, body: dict, ctx: "_Ctx") -> None:
        target = Path(self._req(body, "file", ctx))
        if not target.is_absolute():
            target = ctx.file.parent / target
        child = ctx.scope.child()
        args = body.get("arg", [])
        if not isinstance(args, list):
            raise ctx.error("key 'arg' must be a list of {name, value}")
        for a in args:
            if not isinstance(a, dict) or set(a) - {"name", "value"} or "name" not in a:
                raise ctx.error(f"key 'arg': each entry is {{name, value}}, got {a!r}")
            child.config[self.subst(a["name"], ctx)] = self.subst(a.get("value"), ctx)
        if target.resolve() in self.stack:
            raise ctx.error(f"include of {target} would recurse")
        self.parse_file(target, child, where=f"{ctx.file}: {ctx.where}: ")

    def _bool(self, value: Any, key: str, ctx: "_Ctx") -> bool:
        text = self.subst(value, ctx).strip().lower()
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise ctx.error(f"key '{key}' must be true or false, got {text!r}")

    def _float(self, value: Any, key: str, ctx: "_Ctx") -> float:
        try:
            f = float(self.subst(value, ctx))
        except ValueError:
            raise ctx.error(f"key '{key}' must be a number, got {value!r}") from None
        if not f >= 0.0:
            raise ctx.error(f"key '{key}' must be non-negative, got {f}")
        return f

    def _e_node(self, body: dict, ctx: "_Ctx") -> None:
        pkg = self._req(body, "pkg", ctx)
        exe = self._req(body, "exec", ctx)
        try:
            path = self.resolver(pkg, exe)
        except FileNotFoundError as exc:
            raise ctx.error(str(exc)) from None
        name = self.subst(body["name"], ctx) if body.get("name") is not None else None
        cmd: list[str] = [str(path)]
        if body.get("args") is not None:
            cmd += self._cmdline(body["args"], ctx)
        ros: list[str] = []
        if body.get("ros_args") is not None:
            ros += self._cmdline(body["ros_args"], ctx)
        if name:
            ros += ["-r", f"__node:={name}"]
        ns = ctx.scope.namespace
        if body.get("namespace") is not None:
            own = self.subst(body["namespace"], ctx)
            ns = own if own.startswith("/") else _join_ns(ns, own)
        if ns not in ("", "/"):
            ros += ["-r", f"__ns:={'/' + ns.strip('/')}"]
        files, inline = self._params(body.get("param"), ctx)
        for f in files:
            ros += ["--params-file", f]
        if inline:
            ros += ["--params-file", self._write_params(inline, name or exe)]
        for k, v in self._remaps(body.get("remap"), ctx):
            ros += ["-r", f"{k}:={v}"]
        if ros:
            cmd += ["--ros-args", *ros]
        output = self.subst(body.get("output", "screen"), ctx)
        if output not in ("screen", "log", "both"):
            raise ctx.error(f"key 'output' must be screen, log or both, got {output!r}")
        if "respawn" in body and self._bool(body["respawn"], "respawn", ctx):
            raise ctx.error("key 'respawn': true is not supported by this runner (a node that dies is reported, "
                            "and with on_exit: shutdown the whole graph stops)")
        required = False
        if "on_exit" in body:
            what = self.subst(body["on_exit"], ctx)
            if what != "shutdown":
                raise ctx.error(f"key 'on_exit' must be 'shutdown' (as in ros2 launch), got {what!r}")
            required = True
        env = dict(ctx.scope.env)
        if body.get("env") is not None:
            if not isinstance(body["env"], list):
                raise ctx.error("key 'env' must be a list of {name, value}")
            for e in body["env"]:
                if not isinstance(e, dict) or set(e) != {"name", "value"}:
                    raise ctx.error(f"key 'env': each entry is {{name, value}}, got {e!r}")
                env[self.subst(e["name"], ctx)] = self.subst(e["value"], ctx)
        display = name or (self.subst(body["exec_name"], ctx) if body.get("exec_name") else exe)
        taken = {n.name for n in self.nodes}
        if display in taken:
            k = 2
            while f"{display}-{k}" in taken:
                k += 1
            display = f"{display}-{k}"
        self.nodes.append(NodeSpec(
            name=display, cmd=cmd, env=env, required=required, output=output,
            sigterm_timeout=self._float(body.get("sigterm_timeout", 5.0), "sigterm_timeout", ctx),
            sigkill_timeout=self._float(body.get("sigkill_timeout", 5.0), "sigkill_timeout", ctx),
            cwd=self.subst(body["cwd"], ctx) if body.get("cwd") is not None else None,
            origin=f"{ctx.file}: {ctx.where}"))

    def _cmdline(self, raw: Any, ctx: "_Ctx") -> list[str]:
        """Split like a shell; a substitution's result stays one argument (as in ros2 launch)."""
        text = str(raw)
        tokens: list[str] = []
        cur: list[str] = []
        depth, quote = 0, ""
        for c in text:
            if quote:
                quote = "" if c == quote else quote
            elif c in "'\"":
                quote = c
            elif c == "(" and cur and cur[-1] == "$":
                depth += 1
            elif c == ")" and depth:
                depth -= 1
            elif c.isspace() and not depth:
                if cur:
                    tokens.append("".join(cur))
                    cur = []
                continue
            cur.append(c)
        if cur:
            tokens.append("".join(cur))
        out = []
        for tok in tokens:
            if "$(" in tok:
                out.append(self.subst(tok, ctx))
            else:
                try:
                    out.extend(shlex.split(tok))
                except ValueError as exc:
                    raise ctx.error(f"cannot split {text!r}: {exc}") from None
        return out

    def _remaps(self, raw: Any, ctx: "_Ctx") -> list[tuple[str, str]]:
        if raw is None:
            return []
        if not isinstance(raw, list):
            raise ctx.error("key 'remap' must be a list of {from, to}")
        out = []
        for r in raw:
            if not isinstance(r, dict) or set(r) != {"from", "to"}:
                raise ctx.error(f"key 'remap': each entry is {{from, to}}, got {r!r}")
            out.append((self.subst(r["from"], ctx), self.subst(r["to"], ctx)))
        return out

    def _params(self, raw: Any, ctx: "_Ctx") -> tuple[list[str], dict]:
        if raw is None:
            return [], {}
        if not isinstance(raw, list):
            raise ctx.error("key 'param' must be a list of {name, value} or {from: file}")
        files: list[str] = []
        inline: dict[str, Any] = {}
        for p in raw:
            if not isinstance(p, dict):
                raise ctx.error(f"key 'param': each entry is {{name, value}} or {{from: file}}, got {p!r}")
            if "from" in p:
                if set(p) != {"from"}:
                    raise ctx.error(f"key 'param': 'from' takes no other keys (got {sorted(p)})")
                f = Path(self.subst(p["from"], ctx))
                if not f.is_absolute():
                    f = ctx.file.parent / f
                if not f.is_file():
                    raise ctx.error(f"key 'param': parameter file {f} does not exist")
                files.append(str(f))
            else:
                inline.update(self._nested(p, ctx, ""))
        return files, _unflatten(inline)

    def _nested(self, p: dict, ctx: "_Ctx", prefix: str) -> dict[str, Any]:
        bad = set(p) - {"name", "value", "param"}
        if bad:
            raise ctx.error(f"key 'param': unknown key '{sorted(bad)[0]}' (allowed: name, value, param, from)")
        if "name" not in p:
            raise ctx.error(f"key 'param': entry without 'name': {p!r}")
        name = prefix + self.subst(p["name"], ctx)
        if "param" in p:
            if "value" in p or not isinstance(p["param"], list):
                raise ctx.error(f"key 'param': '{name}' has either a value or a list of nested params")
            out: dict[str, Any] = {}
            for q in p["param"]:
                if not isinstance(q, dict):
                    raise ctx.error(f"key 'param': nested entries of '{name}' must be mappings")
                out.update(self._nested(q, ctx, name + "."))
            return out
        if "value" not in p:
            raise ctx.error(f"key 'param': '{name}' has no value")
        return {name: self._value(p["value"], ctx)}

    def _value(self, v: Any, ctx: "_Ctx") -> Any:
        if isinstance(v, list):
            return [self._value(x, ctx) for x in v]
        if isinstance(v, str):
            text = self.subst(v, ctx)
            if text == v and "$(" not in v:
                return v  # a YAML string stays a string
            try:  # launch_ros infers the type of a substituted value with a YAML load
                loaded = yaml.safe_load(text)
            except yaml.YAMLError:
                return text
            return loaded if isinstance(loaded, (bool, int, float, str, list)) else text
        return v

    def _write_params(self, params: dict, label: str) -> str:
        if self.tmpdir is None:
            self.tmpdir = Path(tempfile.mkdtemp(prefix="exo_launch_params_", dir=self.params_dir))
        self.counter += 1
        path = self.tmpdir / f"{self.counter:02d}_{label.replace('/', '_')}.yaml"
        path.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False), encoding="utf-8")
        return str(path)


@dataclass
class _Ctx:
    file: Path
    where: str
    scope: _Scope

    def error(self, msg: str) -> LaunchFileError:
        return LaunchFileError(f"{self.file}: {self.where}: {msg}")


def _join_ns(base: str, ns: str) -> str:
    return "/" + "/".join(x for x in (base.strip("/"), ns.strip("/")) if x)


def _unflatten(flat: dict[str, Any]) -> dict[str, Any]:
    """``{'a.b': 1}`` -> ``{'a': {'b': 1}}`` (the params-file form of nested names)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        parts = key.split(".")
        for part in parts[:-1]:
            d = d.setdefault(part, {})
        d[parts[-1]] = value
    return out


def parse_launch_args(items: list[str]) -> dict[str, str]:
    """``['a:=1', 'b:=x']`` -> ``{'a': '1', 'b': 'x'}``; anything else is an error."""
    out: dict[str, str] = {}
    for item in items:
        if ":=" not in item or item.startswith(":="):
            raise LaunchFileError(f"launch argument {item!r} is not of the form name:=value")
        k, v = item.split(":=", 1)
        out[k] = v
    return out


def parse_launch_file(path: str | Path, launch_args: dict[str, str] | None = None, *,
                      resolver: Resolver = default_resolver, share_finder: ShareFinder = default_share_finder,
                      prefix_finder: ShareFinder = default_prefix_finder,
                      params_dir: str | Path | None = None) -> LaunchPlan:
    """Parse a YAML launch file into the processes to start. Raises :class:`LaunchFileError`."""
    p = _Parser(resolver, share_finder, prefix_finder, Path(params_dir) if params_dir else None)
    scope = _Scope(dict(launch_args or {}), "", {})
    try:
        p.parse_file(Path(path), scope)
    except BaseException:
        LaunchPlan([], {}, {}, p.tmpdir).cleanup()
        raise
    return LaunchPlan(p.nodes, p.args, scope.config, p.tmpdir, p.files)


def find_launch_file(first: str, second: str | None = None, share_finder: ShareFinder = default_share_finder) -> Path:
    """``launch file.yaml`` or ``launch <pkg> <file>`` (searched under the package's share directory)."""
    if second is None:
        path = Path(first)
        if not path.is_file():
            raise LaunchFileError(f"launch file {path} does not exist")
        return path
    try:
        share = share_finder(first)
    except FileNotFoundError as exc:
        raise LaunchFileError(str(exc)) from None
    direct = share / second
    if direct.is_file():
        return direct
    found = sorted(p for p in share.rglob(Path(second).name) if p.is_file())
    if len(found) == 1:
        return found[0]
    if not found:
        raise LaunchFileError(f"no launch file '{second}' in package '{first}' ({share})")
    raise LaunchFileError(f"launch file name '{second}' is ambiguous in package '{first}': "
                          f"{', '.join(str(f) for f in found)}")
