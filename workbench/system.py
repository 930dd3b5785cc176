"""Assemble blocks and composites into one symbolic DAE.

The system is the semi-explicit DAE

    dx/dt = f(t, x, z, p, u),     0 = g(t, x, z, p, u),     y = h(t, x, z, p, u)

with named states ``x``, algebraic variables ``z``, parameters ``p``, external
inputs ``u`` (piecewise constant in a run) and outputs ``y``. Names are dotted,
``block.local``. The vectors the solver sees are *scaled*: the state entry is
``value / scale`` with the scale the block declared; every public accessor
(names, defaults, results) is in physical SI units.

Connections are ``(a, b)`` pairs of qualified names; what they join is read
from the names:

* two **flanges** (``("shaft.b", "load.flange")``, order free): the flanges
  meet at one node. The node is a rigid body when a block declares a
  :class:`~workbench.block.Body` on it (its angle and speed become states
  named after the first body, its inertia is the sum of what the blocks
  attach there) or is moved by a motion source (one flange declared with
  ``motion=True``). The torque balance ``J a = -Σ torque received`` and the
  equality of the angles are made here, not by the user.
* two **power ports** (``("inv.ac", "pmsm.ac")``): every voltage and current
  pair of the connector is wired, from the side that imposes it.
* an **output** and an **input** (``("ctrl.u_q", "inv.u_q_ref")``): a signal
  wire. An input declared ``many=True`` sums its sources; any other takes
  exactly one.

Every connection is checked: names exist (the valid ones are listed), units
have the same dimension, a connection is not listed twice, every input is
connected unless it is declared external (``external=[...]`` or
``Port(external=True)``) or sums its sources (no source: the empty sum, 0),
every node has inertia or a motion source.
Substitutions are ordered by a dependency graph, so assembly is linear in
the size of the system and a true algebraic loop (a signal that depends on
itself without passing a state or an algebraic variable) is named at once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from workbench.block import Block, Equations, FlangeSymbols, Parameter, Port, PowerPort, Symbols, Variable
from workbench.composite import Composite
from workbench.errors import InputError, unknown_name
from workbench.units import dimension

FLANGE_QUANTITIES = ("angle", "speed", "accel", "inertia", "torque_others")
"""What a block sees of the node at each of its flanges (:class:`~workbench.block.FlangeSymbols`)."""


@dataclass(frozen=True)
class Signal:
    """Description of one named entry of x, z, p, u or y."""

    name: str
    unit: str
    doc: str = ""


@dataclass(frozen=True)
class BodyInfo:
    """A rigid body of the system: a node with inertia (the Body protocol, resolved).

    Attributes
    ----------
    name : str
        The node's name (its first body's); states ``<name>.angle``, ``<name>.speed``.
    inertia : casadi.MX
        Total inertia at the node, kg m², an expression of the system's ``p``.
    flanges : tuple of str
        Qualified names of the flanges that meet there.
    tags : tuple of str
        Union of the tags of the bodies declared there (e.g. ``"planet"``).
    """

    name: str
    inertia: ca.MX
    flanges: tuple[str, ...]
    tags: tuple[str, ...]

    @property
    def angle(self) -> str:
        return f"{self.name}.angle"

    @property
    def speed(self) -> str:
        return f"{self.name}.speed"


@dataclass(frozen=True)
class ElasticInfo:
    """A compliant element of the system (the Elastic protocol, qualified names).

    ``state`` the deflection state, ``force`` the output it produces,
    ``angle_inputs`` the flange quantities (``"<block>.<flange>.angle"``)
    its stiffness depends on, ``phase_parameter`` the parameter shifting
    its stiffness over one period (or None).
    """

    block: str
    state: str
    force: str
    kind: str
    angle_inputs: tuple[str, ...] = ()
    phase_parameter: str | None = None


@dataclass(frozen=True)
class StorageInfo:
    """Stored energy of a block (the Storage protocol, qualified names)."""

    block: str
    kind: str
    energy: str | None
    currents: tuple[str, ...]
    fluxes: tuple[str, ...]
    factor: float


@dataclass
class _Decl:
    """What one block declares, with its qualified names."""

    block: Block
    states: list[Variable]
    algebraics: list[Variable]
    parameters: list[Parameter]
    inputs: dict[str, Port]
    outputs: dict[str, Port]
    flanges: dict[str, object]
    motion: list[str]
    connectors: dict[str, PowerPort]


@dataclass
class _Node:
    points: list[str] = field(default_factory=list)  # qualified flange points (block flanges and junctions)
    members: list[tuple[str, str]] = field(default_factory=list)  # (block, flange), in block order
    motion: list[tuple[str, str]] = field(default_factory=list)
    bodies: list = field(default_factory=list)  # (block, Body)


class _UnionFind:
    def __init__(self):
        self.parent: dict[str, str] = {}

    def add(self, a: str) -> None:
        self.parent.setdefault(a, a)

    def find(self, a: str) -> str:
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a: str, b: str) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


def _vcat(items: Sequence) -> ca.MX:
    return ca.vertcat(*items) if len(items) else ca.MX(0, 1)


class System:
    """A drivetrain: blocks, composites and connections, as one symbolic DAE.

    Parameters
    ----------
    blocks : sequence of Block or Composite
        Components; names must be unique. Composites are flattened: their
        members become blocks of the system.
    connections : iterable of (str, str)
        Flange, power-port and signal connections (module docstring).
    external : iterable of str
        Inputs (block or composite inputs) that are external inputs of the
        system: their values are given to the run (``inputs={...}``, or the
        port's default).
    derived : dict, optional
        Parameter name → function ``f(P) -> expression`` of the other
        parameters (``P[name]`` is a parameter's symbol): the parameter is
        no longer free but follows the ones it is derived from at run time
        (e.g. a speed-loop gain designed for the shaft inertia). Overriding it
        is an error naming its sources.
    freeze : iterable of str
        Flange quantities (``"<block>.<flange>.angle"``, ...) or inputs that
        are cut from their sources and become external inputs under that
        name (used by linearisation to hold a gear mesh's phase).
    name : str
        Name of the system (goes into result metadata).

    Notes
    -----
    The CasADi functions are built on first use and cached (:meth:`cached`);
    parameters are symbolic, so changing a value needs no rebuild.
    """

    def __init__(
        self,
        blocks: Sequence[Block | Composite],
        connections: Iterable[tuple[str, str]] = (),
        *,
        external: Iterable[str] = (),
        derived: Mapping[str, Callable] | None = None,
        freeze: Iterable[str] = (),
        name: str = "system",
    ):
        self.name = name
        self._spec: dict[str, Any] = {
            "blocks": list(blocks),
            "connections": [tuple(c) for c in connections],
            "external": list(external),
            "derived": dict(derived or {}),
            "freeze": list(freeze),
        }
        self._cache: dict = {}
        self._build(**self._spec)

    # ================================================================ build
    def _build(self, blocks, connections, external, derived, freeze):
        self.blocks: dict[str, Block] = {}
        self.composites: dict[str, Composite] = {}
        flat_connections: list[tuple[str, str]] = []
        junctions: dict[str, object] = {}
        alias_ports: dict[str, Port] = {}  # exported composite inputs and outputs
        alias_outputs: list[str] = []
        composite_connectors: dict[str, tuple[str, PowerPort]] = {}
        self._composite_wires: set[tuple[str, str]] = set()  # connections given by composites (their insides)
        self._flatten(blocks, flat_connections, junctions, alias_ports, alias_outputs, composite_connectors)
        for c in connections:
            if len(c) != 2 or not all(isinstance(e, str) for e in c):
                raise InputError("connections", f"each connection is a pair of names (a, b), got {c!r}")
        flat_connections += list(connections)
        self.connections = flat_connections
        seen: set = set()
        for c in flat_connections:
            if c in seen or (c[1], c[0]) in seen:
                raise InputError(
                    f"{c[0]} -> {c[1]}",
                    "connection listed twice; list each connection once (a summing input would count the source twice)",
                )
            seen.add(c)

        decls = {b.name: self._declare(b) for b in self.blocks.values()}
        # ---------------------------------------------------------- classify connections
        flange_points: dict[str, tuple[str, str] | None] = {
            f"{b}.{f}": (b, f) for b, d in decls.items() for f in d.flanges
        }
        flange_points |= {j: None for j in junctions}
        connectors = {f"{b}.{k}": (b, c) for b, d in decls.items() for k, c in d.connectors.items()}
        connectors |= composite_connectors
        uf = _UnionFind()
        for q in flange_points:
            uf.add(q)
        wires: list[tuple[str, str]] = []
        for a, b in flat_connections:
            if a in flange_points or b in flange_points:
                for e in (a, b):
                    if e not in flange_points:
                        raise InputError(
                            f"{a} -> {b}",
                            f"'{e}' is not a flange; a flange connects only to a flange "
                            f"(flanges: {', '.join(sorted(flange_points)[:40])})",
                        )
                uf.union(a, b)
            elif a in connectors or b in connectors:
                wires += self._expand_connector(a, b, connectors)
            else:
                wires.append((a, b))

        # ---------------------------------------------------------- nodes
        nodes: dict[str, _Node] = {}
        for q in flange_points:
            nodes.setdefault(uf.find(q), _Node()).points.append(q)
        point_node = {q: uf.find(q) for q in flange_points}
        for bname, d in decls.items():
            for f in d.flanges:
                n = nodes[point_node[f"{bname}.{f}"]]
                n.members.append((bname, f))
                if f in d.motion:
                    n.motion.append((bname, f))
            for body in d.block.bodies():
                if body.flange not in d.flanges:
                    raise unknown_name("flange", f"{bname}.{body.flange}", (f"{bname}.{f}" for f in d.flanges))
                nodes[point_node[f"{bname}.{body.flange}"]].bodies.append((bname, body))
        for key in [k for k, n in nodes.items() if not n.members]:
            del nodes[key]  # composite junctions nothing is connected to
        for n in nodes.values():
            if len(n.motion) > 1:
                raise InputError(
                    ", ".join(f"{b}.{f}" for b, f in n.motion),
                    "two motion sources prescribe the motion of one node; keep one",
                )
            if not n.motion and not n.bodies:
                raise InputError(
                    ", ".join(sorted(n.points)),
                    "these flanges meet at a node with no inertia and no motion source: connect an "
                    "Inertia (or give a component its inertia there) or hold it with Fixed/MotionTarget",
                )

        # ---------------------------------------------------------- symbols and equations
        t = ca.MX.sym("t")
        x_syms: list[ca.MX] = []
        z_syms: list[ca.MX] = []
        p_syms: list[ca.MX] = []
        x_sig: list[Signal] = []
        z_sig: list[Signal] = []
        x_scale: list[float] = []
        z_scale: list[float] = []
        x_start: list[float] = []
        z_start: list[float] = []
        x_kind: list[str] = []
        x_owner: list[str] = []
        p_decl: list[tuple[str, Parameter, float]] = []
        p_by_name: dict[str, ca.MX] = {}
        outputs: dict[str, ca.MX] = {}
        out_sig: dict[str, Signal] = {}
        ode: dict[str, ca.MX] = {}
        alg: list[ca.MX] = []
        alg_names: list[str] = []
        clamp_outputs: list[str] = []
        graph = _Graph()
        node_state: dict[str, tuple] = {}  # node key -> (angle, speed) of its states (physical)
        node_name: dict[str, str] = {}
        start_params: list[tuple[int, str]] = []
        eqs: dict[str, Equations] = {}

        def new_output(q: str, expr, unit: str, doc: str = ""):
            if q in outputs:
                raise InputError(q, "two outputs of the system have this name; rename a block")
            outputs[q] = expr
            out_sig[q] = Signal(q, unit, doc)

        for bname, d in decls.items():
            b = d.block
            # the states of the nodes this block's bodies own (the first body declared on a free node)
            for body in b.bodies():
                key = point_node[f"{bname}.{body.flange}"]
                n = nodes[key]
                if n.motion or key in node_name or n.bodies[0] != (bname, body):
                    continue
                node_name[key] = body.name
                pair = []
                for q, unit, scale, doc in (
                    (f"{body.name}.angle", "rad", body.angle_scale, "rotation angle"),
                    (f"{body.name}.speed", "rad/s", body.speed_scale, "angular speed"),
                ):
                    sym = ca.MX.sym(q)
                    x_syms.append(sym)
                    x_sig.append(Signal(q, unit, doc))
                    x_scale.append(float(scale))
                    x_start.append(0.0)
                    x_kind.append("mechanical")
                    x_owner.append(bname)
                    pair.append(scale * sym)
                    new_output(q, pair[-1], unit, doc)
                node_state[key] = tuple(pair)
            bx, bz, bp, bu = {}, {}, {}, {}
            for v in d.states:
                q = f"{bname}.{v.name}"
                sym = ca.MX.sym(q)
                x_syms.append(sym)
                bx[v.name] = v.scale * sym
                x_sig.append(Signal(q, v.unit, v.doc))
                x_scale.append(v.scale)
                x_kind.append(v.kind)
                x_owner.append(bname)
                if isinstance(v.start, str):
                    if v.start not in {prm.name for prm in d.parameters}:
                        raise unknown_name(
                            "parameter", f"{bname}.{v.start}", (f"{bname}.{prm.name}" for prm in d.parameters)
                        )
                    start_params.append((len(x_start), f"{bname}.{v.start}"))
                    x_start.append(b.value(v.start))
                else:
                    x_start.append(float(v.start))
            for v in d.algebraics:
                q = f"{bname}.{v.name}"
                sym = ca.MX.sym(q)
                z_syms.append(sym)
                bz[v.name] = v.scale * sym
                z_sig.append(Signal(q, v.unit, v.doc))
                z_scale.append(v.scale)
                z_start.append(b.value(v.start) if isinstance(v.start, str) else float(v.start))
            for prm in d.parameters:
                q = f"{bname}.{prm.name}"
                sym = ca.MX.sym(q)
                p_syms.append(sym)
                p_by_name[q] = sym
                bp[prm.name] = sym
                p_decl.append((q, prm, b.value(prm.name)))
            for iname in d.inputs:
                bu[iname] = graph.symbol(f"{bname}.{iname}")
            fl = {}
            for f in d.flanges:
                fl[f] = FlangeSymbols(
                    *(graph.symbol(f"{bname}.{f}.{k}") for k in FLANGE_QUANTITIES),
                    prescribed=bool(nodes[point_node[f"{bname}.{f}"]].motion),
                )
            eq = b.equations(Symbols(bname, t, bx, bz, bp, bu, fl))
            if not isinstance(eq, Equations):
                raise TypeError(f"{b!r}.equations must return Equations, got {type(eq).__name__}")
            self._check_equations(bname, d, eq)
            eqs[bname] = eq
            for v in d.states:
                ode[f"{bname}.{v.name}"] = eq.ode[v.name] / v.scale
            for rname, r in eq.alg.items():
                alg.append(r)
                alg_names.append(f"{bname}.{rname}")
            for v in d.states:
                new_output(f"{bname}.{v.name}", bx[v.name], v.unit, v.doc)
            for v in d.algebraics:
                new_output(f"{bname}.{v.name}", bz[v.name], v.unit, v.doc)
            for oname, expr in eq.out.items():
                o = d.outputs[oname]
                new_output(f"{bname}.{oname}", expr, o.unit, o.doc)
                if o.kind == "clamp":
                    clamp_outputs.append(f"{bname}.{oname}")

        if len(alg) != len(z_syms):
            raise InputError(
                "system", f"{len(z_syms)} algebraic variables but {len(alg)} algebraic residuals; they must match"
            )

        # ---------------------------------------------------------- node equations
        x_pos = {s.name: i for i, s in enumerate(x_sig)}
        zero = ca.MX(0.0)
        self.bodies: list[BodyInfo] = []
        for key, n in nodes.items():
            J = zero
            for bname, f in n.members:
                if f in eqs[bname].inertia:
                    J = J + eqs[bname].inertia[f]
            blocks_here = list(dict.fromkeys(bname for bname, _ in n.members))
            received = {
                bname: [eqs[bname].torque[f] for bb, f in n.members if bb == bname and f in eqs[bname].torque]
                for bname in blocks_here
            }
            if n.motion:
                mb, mf = n.motion[0]
                angle, speed, accel = eqs[mb].motion[mf]
            else:
                angle, speed = node_state[key]
                total = [tq for bname in blocks_here for tq in received[bname]]
                accel = (-_sum(total) if total else zero) / J
                name = node_name[key]
                ode[f"{name}.angle"] = speed / x_scale[x_pos[f"{name}.angle"]]
                ode[f"{name}.speed"] = accel / x_scale[x_pos[f"{name}.speed"]]
                new_output(f"{name}.accel", accel, "rad/s^2", "angular acceleration")
                tags: list[str] = []
                for _, body in n.bodies:
                    tags += [tg for tg in body.tags if tg not in tags]
                self.bodies.append(BodyInfo(name, J, tuple(sorted(n.points)), tuple(tags)))
            for bname in blocks_here:
                others = [tq for other in blocks_here if other != bname for tq in received[other]]
                values = {
                    "angle": angle,
                    "speed": speed,
                    "accel": accel,
                    "inertia": J,
                    "torque_others": -_sum(others) if others else zero,
                }
                for bb, f in n.members:
                    if bb == bname:
                        for k in FLANGE_QUANTITIES:
                            graph.define(f"{bname}.{f}.{k}", values[k])
            # bodies that do not name the node: their angle, speed and acceleration under their own names
            for _, body in n.bodies:
                if node_name.get(key) != body.name:
                    for k, unit, v in (("angle", "rad", angle), ("speed", "rad/s", speed), ("accel", "rad/s^2", accel)):
                        new_output(f"{body.name}.{k}", v, unit)

        # ---------------------------------------------------------- signal wiring
        sinks: dict[str, Port] = {f"{b}.{i}": p for b, d in decls.items() for i, p in d.inputs.items()}
        for q, port in alias_ports.items():
            graph.symbol(q)
            sinks[q] = port
        source_units = {q: s.unit for q, s in out_sig.items()} | {q: p.unit for q, p in alias_ports.items()}
        src_of: dict[str, list[str]] = {q: [] for q in sinks}
        exported_outputs = set(alias_outputs)
        for a, b in wires:
            if a not in source_units and a in sinks and b in source_units:
                raise InputError(
                    f"{a} -> {b}", f"'{a}' is an input and '{b}' a signal; connect signal -> input: ({b!r}, {a!r})"
                )
            if a not in source_units:
                raise unknown_name("signal", a, source_units)
            if b not in sinks and b in source_units:
                raise InputError(f"{a} -> {b}", f"'{b}' is an output, not an input; connect a signal to an input")
            if b not in sinks:
                raise unknown_name("input", b, sinks)
            if b in exported_outputs and (a, b) not in self._composite_wires:
                raise InputError(
                    f"{a} -> {b}",
                    f"'{b}' is an output of composite '{b.rsplit('.', 1)[0]}'; only its members drive it (its connections())",
                )
            ua, ub = source_units[a], sinks[b].unit
            if dimension(ua) != dimension(ub):
                raise InputError(f"{a} -> {b}", f"unit mismatch: '{a}' is in {ua}, '{b}' expects {ub}")
            src_of[b].append(a)
        flange_quantities = {
            f"{q}.{k}": k for q, bf in flange_points.items() if bf is not None for k in FLANGE_QUANTITIES
        }
        self._signal_sources = {q: tuple(v) for q, v in src_of.items()}
        self._alias_names = set(alias_ports)
        frozen = list(dict.fromkeys(freeze))
        for q in frozen:
            if q not in sinks and q not in flange_quantities:
                raise unknown_name(
                    "input or flange quantity", q, list(sinks) + [f for f in flange_quantities if f.endswith(".angle")]
                )
        external = list(external)
        for e in external:
            if e not in sinks:
                raise unknown_name("input", e, sinks)
            if src_of[e] and e not in frozen:
                raise InputError(
                    e,
                    f"declared external but connected to {', '.join(src_of[e])}; drop the connection, "
                    "or freeze the input (freeze=[...]) to cut it from its source",
                )
        u_syms: list[ca.MX] = []
        u_sig: list[Signal] = []
        u_default: list[float] = []
        missing = []
        for q, port in sinks.items():
            srcs = src_of[q]
            if q in frozen:
                continue
            if len(srcs) > 1 and not port.many:
                raise InputError(q, f"input takes one source, got {len(srcs)}: {srcs}")
            if srcs:
                graph.define(q, _sum([graph.symbol(s) if s in alias_ports else outputs[s] for s in srcs]))
            elif port.many and q not in external:
                graph.define(q, ca.MX(0.0))  # a summing input with no source: the empty sum
            elif q in external or port.external:
                sym = ca.MX.sym(q)
                u_syms.append(sym)
                u_sig.append(Signal(q, port.unit, port.doc))
                u_default.append(port.default)
                graph.define(q, sym)
            elif q in exported_outputs:
                raise InputError(
                    q,
                    f"output of composite '{q.rsplit('.', 1)[0]}' has no source; wire a member's output to it "
                    "in the composite's connections()",
                )
            else:
                missing.append(q)
        if missing:
            raise InputError(
                missing[0],
                f"{len(missing)} input(s) not connected: {', '.join(missing)}; connect them or "
                "declare them external (System(..., external=[...]) or an Input block)",
            )
        quantity_units = {
            "angle": "rad",
            "speed": "rad/s",
            "accel": "rad/s^2",
            "inertia": "kg m^2",
            "torque_others": "N m",
        }
        for q in frozen:
            unit = sinks[q].unit if q in sinks else quantity_units[flange_quantities[q]]
            sym = ca.MX.sym(q)
            u_syms.append(sym)
            u_sig.append(Signal(q, unit, "held at its operating-point value"))
            u_default.append(0.0)
            graph.define(q, sym, replace=True)
        for q in alias_outputs:
            new_output(q, graph.symbol(q), alias_ports[q].unit, alias_ports[q].doc)

        # ---------------------------------------------------------- resolve in dependency order
        finish = graph.resolver()
        self.t = t
        self.x = _vcat(x_syms)
        self.z = _vcat(z_syms)
        self.u = _vcat(u_syms)
        y_names = list(outputs)
        ode_expr, alg_expr, y_expr, body_J = finish(
            [[ode[s.name] for s in x_sig], alg, [outputs[n] for n in y_names], [bi.inertia for bi in self.bodies]]
        )
        # ---------------------------------------------------------- derived parameters
        self.derived: dict[str, tuple[str, ...]] = {}
        self._derived_expr: dict[str, ca.MX] = {}
        p_free = [(q, prm, v, sym) for (q, prm, v), sym in zip(p_decl, p_syms)]
        d_syms: list = []
        d_exprs: list = []
        if derived:
            for q, fn in derived.items():
                if q not in p_by_name:
                    raise unknown_name("parameter", q, p_by_name)
                expr = fn(_Lookup("parameter", p_by_name))
                expr = expr if isinstance(expr, ca.MX) else ca.MX(expr)
                deps = {v.name() for v in ca.symvar(expr)}
                bad = sorted((deps - set(p_by_name)) | (deps & set(derived)))
                if bad:
                    raise InputError(q, f"a derived parameter must be an expression of free parameters; it uses {bad}")
                d_syms.append(p_by_name[q])
                d_exprs.append(expr)
                self.derived[q] = tuple(sorted(deps))
                self._derived_expr[q] = expr
            ode_expr, alg_expr, y_expr, body_J = ca.substitute([ode_expr, alg_expr, y_expr, body_J], d_syms, d_exprs)
            p_free = [e for e in p_free if e[0] not in derived]
        self.p = _vcat([e[3] for e in p_free])
        self.ode, self.alg, self.y = ode_expr, alg_expr, y_expr
        self.bodies = [BodyInfo(b.name, body_J[i], b.flanges, b.tags) for i, b in enumerate(self.bodies)]

        self.x_signals, self.z_signals, self.u_signals = x_sig, z_sig, u_sig
        self.y_signals = [out_sig[n] for n in y_names]
        self.alg_names = alg_names
        self._check_structure(z_sig)
        self.clamp_outputs = clamp_outputs
        self.p_signals = [Signal(q, prm.unit, prm.doc) for q, prm, _, _ in p_free]
        self._p_decl = {q: prm for q, prm, _, _ in p_free}
        self._p_all = {q: prm for q, prm, _ in p_decl}
        self.x_scale = np.array(x_scale, dtype=float)
        self.z_scale = np.array(z_scale, dtype=float)
        self.x_kinds = tuple(x_kind)
        self.x_owners = tuple(x_owner)
        """The block each state belongs to (a body's node states: the body's block)."""
        self._x_start = np.array(x_start, dtype=float)
        self._start_params = start_params
        self.z_start = np.array(z_start, dtype=float)
        self.p_default = np.array([v for _, _, v, _ in p_free], dtype=float)
        self.u_default = np.array(u_default, dtype=float)
        self.digital_blocks = [n for n, b in self.blocks.items() if b.digital]
        self.elastic_elements = [
            ElasticInfo(
                bname,
                f"{bname}.{el.state}",
                f"{bname}.{el.force}",
                el.kind,
                tuple(f"{bname}.{f}.angle" for f in el.angle_flanges),
                None if el.phase_parameter is None else f"{bname}.{el.phase_parameter}",
            )
            for bname, d in decls.items()
            for el in d.block.elastic()
        ]
        self.storages = [
            StorageInfo(
                bname,
                st.kind,
                None if st.energy is None else f"{bname}.{st.energy}",
                tuple(f"{bname}.{c}" for c in st.currents),
                tuple(f"{bname}.{fl}" for fl in st.fluxes),
                float(st.factor),
            )
            for bname, d in decls.items()
            for st in d.block.storages()
        ]
        self.flange_nodes = {
            q: node_name.get(point_node[q], point_node[q]) for q in flange_points if point_node[q] in nodes
        }
        """Flange → name of its node (the body's name, or for a moved node its first flange's)."""
        self._flange_expr = {q: graph.resolved[q] for q in flange_quantities if q in graph.resolved}
        self._derived_subst = (d_syms, d_exprs) if derived else None

    # ---------------------------------------------------------------- helpers of the build
    def _check_structure(self, z_sig) -> None:
        """The algebraic equations must determine the algebraic variables (structural rank of dg/dz)."""
        nz = self.z.numel()
        if not nz:
            return
        sp = ca.jacobian_sparsity(self.alg, self.z)
        rank = ca.sprank(sp)
        if rank == nz:
            return
        rows, cols = sp.get_triplet()
        no_var = [n for i, n in enumerate(self.alg_names) if i not in set(rows)]
        no_eq = [zs.name for j, zs in enumerate(z_sig) if j not in set(cols)]
        detail = "; ".join(
            part
            for part in (
                f"equations in no algebraic variable: {', '.join(no_var)}" if no_var else "",
                f"algebraic variables in no equation: {', '.join(no_eq)}" if no_eq else "",
            )
            if part
        )
        raise InputError(
            "system",
            f"the algebraic equations do not determine the algebraic variables (structural rank {rank} of {nz})"
            + (f": {detail}" if detail else "")
            + "; a constraint between members that are all held or prescribed has no force left to find",
        )

    def _flatten(self, items, connections, junctions, alias_ports, alias_outputs, composite_connectors):
        for item in items:
            if isinstance(item, Composite):
                if item.name in self.composites or item.name in self.blocks:
                    raise InputError(
                        "blocks", f"two blocks or composites are named '{item.name}'; names must be unique"
                    )
                self.composites[item.name] = item
                members = list(item.members())
                for m in members:
                    if not m.name.startswith(item.name + "."):
                        raise InputError(
                            m.name, f"a member of composite '{item.name}' must be named '{item.name}.<local>'"
                        )
                for f in item.flanges():
                    junctions[f"{item.name}.{f.name}"] = f
                for p in item.inputs():
                    alias_ports[f"{item.name}.{p.name}"] = p
                for p in item.outputs():
                    q = f"{item.name}.{p.name}"
                    alias_ports[q] = p
                    alias_outputs.append(q)
                for c in item.connectors():
                    composite_connectors[f"{item.name}.{c.name}"] = (item.name, c)
                self._flatten(members, connections, junctions, alias_ports, alias_outputs, composite_connectors)
                inside = [tuple(c) for c in item.connections()]
                self._composite_wires.update(inside)
                connections += inside
            elif isinstance(item, Block):
                if item.name in self.blocks or item.name in self.composites:
                    raise InputError("blocks", f"two blocks are named '{item.name}'; block names must be unique")
                self.blocks[item.name] = item
            else:
                raise InputError("blocks", f"expected a Block or Composite, got {type(item).__name__}")

    @staticmethod
    def _declare(b: Block) -> _Decl:
        def unique(kind, items):
            out = {}
            for it in items:
                if it.name in out:
                    raise InputError(f"{b.name}.{it.name}", f"{kind} declared twice")
                out[it.name] = it
            return out

        states, alg = list(b.states()), list(b.algebraics())
        unique("state or algebraic variable", states + alg)
        flanges = unique("flange", b.flanges())
        return _Decl(
            b,
            states,
            alg,
            list(unique("parameter", b.parameters()).values()),
            unique("input", b.inputs()),
            unique("output", b.outputs()),
            flanges,
            [f for f, fl in flanges.items() if getattr(fl, "motion", False)],
            unique("connector", b.connectors()),
        )

    @staticmethod
    def _check_equations(bname: str, d: _Decl, eq: Equations) -> None:
        names = {v.name for v in d.states}
        missing, extra = names - set(eq.ode), set(eq.ode) - names
        if missing or extra:
            raise InputError(
                bname,
                f"ode must give exactly the states {sorted(names)}; missing {sorted(missing)}, extra {sorted(extra)}",
            )
        if set(eq.out) != set(d.outputs):
            raise InputError(bname, f"outputs must be exactly {sorted(d.outputs)}, got {sorted(eq.out)}")
        for keys in (eq.torque, eq.inertia, eq.motion):
            bad = set(keys) - set(d.flanges)
            if bad:
                raise unknown_name("flange", f"{bname}.{sorted(bad)[0]}", (f"{bname}.{f}" for f in d.flanges))
        if set(eq.motion) != set(d.motion):
            raise InputError(
                bname, f"motion must be given for exactly the motion flanges {d.motion}, got {sorted(eq.motion)}"
            )
        both = set(eq.torque) & set(eq.motion)
        if both:
            raise InputError(
                f"{bname}.{sorted(both)[0]}",
                "a motion flange takes no torque: the motion source's reaction is an output of the block",
            )
        for v in d.outputs.values():
            if v.name in {s.name for s in d.states + d.algebraics}:
                raise InputError(
                    f"{bname}.{v.name}", "output has the name of a state or algebraic variable of the same block"
                )

    @staticmethod
    def _expand_connector(a: str, b: str, connectors: dict) -> list[tuple[str, str]]:
        for e in (a, b):
            if e not in connectors:
                raise InputError(
                    f"{a} -> {b}",
                    f"'{e}' is not an electrical connector; a connector connects only to "
                    f"a connector (connectors: {', '.join(sorted(connectors))})",
                )
        (ba, ca_), (bb, cb) = connectors[a], connectors[b]
        if ca_.kind != cb.kind:
            raise InputError(f"{a} -> {b}", f"connector kinds differ: '{a}' is {ca_.kind}, '{b}' is {cb.kind}")
        if ca_.imposes == cb.imposes:
            raise InputError(
                f"{a} -> {b}",
                f"both connectors impose the {ca_.imposes}; one side imposes the voltage, the other the current",
            )
        if len(ca_.voltage) != len(cb.voltage) or len(ca_.current) != len(cb.current):
            raise InputError(f"{a} -> {b}", "connectors have different numbers of voltage or current ports")
        v_side, c_side = ((ba, ca_), (bb, cb)) if ca_.imposes == "voltage" else ((bb, cb), (ba, ca_))
        wires = [(f"{v_side[0]}.{pv}", f"{c_side[0]}.{pc}") for pv, pc in zip(v_side[1].voltage, c_side[1].voltage)]
        wires += [(f"{c_side[0]}.{pc}", f"{v_side[0]}.{pv}") for pv, pc in zip(v_side[1].current, c_side[1].current)]
        return wires

    # ================================================================ names
    @property
    def x_names(self) -> list[str]:
        return [s.name for s in self.x_signals]

    @property
    def z_names(self) -> list[str]:
        return [s.name for s in self.z_signals]

    @property
    def p_names(self) -> list[str]:
        return [s.name for s in self.p_signals]

    @property
    def u_names(self) -> list[str]:
        return [s.name for s in self.u_signals]

    @property
    def y_names(self) -> list[str]:
        return [s.name for s in self.y_signals]

    def parameter(self, name: str) -> Parameter:
        """Declaration (default, unit, range) of the qualified parameter ``name``."""
        try:
            return self._p_all[name]
        except KeyError:
            raise unknown_name("parameter", name, self._p_decl) from None

    def unit(self, name: str) -> str:
        """SI unit of any named signal (x, z, p, u or y)."""
        for s in self.y_signals + self.p_signals + self.u_signals:
            if s.name == name:
                return s.unit
        raise unknown_name("signal", name, self.y_names + self.p_names + self.u_names)

    def derived_expression(self, name: str) -> ca.MX:
        """The expression (of ``p``) a derived parameter follows."""
        try:
            return self._derived_expr[name]
        except KeyError:
            raise unknown_name("derived parameter", name, self._derived_expr) from None

    def signal_sources(self, sink: str) -> list[str]:
        """The block outputs (or node quantities) that drive input ``sink``, traced through composite ports."""
        if sink not in self._signal_sources:
            raise unknown_name("input", sink, self._signal_sources)
        out: list[str] = []
        for src in self._signal_sources[sink]:
            out += self.signal_sources(src) if src in self._alias_names else [src]
        return out

    def derived_values(self, p: np.ndarray) -> dict[str, float]:
        """The derived parameters' values at the free parameters ``p``, each checked against its declared range.

        Raises
        ------
        InputError
            Naming the derived parameter, its value and the parameters it is derived from.
        """
        if not self._derived_expr:
            return {}
        names = list(self._derived_expr)
        fn = self.cached(
            ("derived_values",), lambda: ca.Function("derived", [self.p], [ca.vertcat(*self._derived_expr.values())])
        )
        values = np.asarray(fn(p), dtype=float).ravel()
        out = {}
        for q, v in zip(names, values):
            try:
                out[q] = self._p_all[q].check(q, v)
            except InputError as err:
                raise InputError(q, f"derived from {', '.join(self.derived[q])}: {err.message}") from None
        return out

    def flange_expression(self, name: str) -> ca.MX:
        """A flange quantity (``"<block>.<flange>.angle"``, ``.speed``, ``.accel``, ``.inertia``,
        ``.torque_others``) as an expression of ``(t, x, z, p, u)`` (scaled x, z)."""
        if name not in self._flange_expr:
            raise unknown_name("flange quantity", name, self._flange_expr)
        e = self._flange_expr[name]
        if self._derived_subst is not None:
            e = ca.substitute([e], *self._derived_subst)[0]
        return e

    def body(self, name: str) -> BodyInfo:
        """The rigid body (node with inertia) called ``name``."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise unknown_name("body", name, [b.name for b in self.bodies])

    # ================================================================ values
    def parameters(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """Parameter vector: declared defaults with ``overrides`` applied and checked.

        Raises
        ------
        InputError
            For an unknown name (the valid ones are listed), a value outside
            the parameter's allowed range, a derived parameter (naming what it
            is derived from) or a build-time constant.
        """
        p = self.p_default.copy()
        index = {n: i for i, n in enumerate(self.p_names)}
        for name, value in (overrides or {}).items():
            if name in self.derived:
                raise InputError(
                    name,
                    f"is derived from {', '.join(self.derived[name])} at run time; override those, "
                    "or build the system without deriving it",
                )
            if name not in index:
                raise unknown_name("parameter", name, index)
            decl = self._p_decl[name]
            if decl.build_time:
                raise InputError(
                    name,
                    "is a build-time constant (it shaped the system when it was built); rebuild the "
                    "system with the new value instead of overriding it at run time"
                    + (f" ({decl.doc})" if decl.doc else ""),
                )
            p[index[name]] = decl.check(name, value)
        self.derived_values(p)  # a derived value outside its range is an error here, before any run
        return p

    def start_state(self, overrides: Mapping[str, float] | None = None, p: np.ndarray | None = None) -> np.ndarray:
        """Physical start state: declared starts (those taken from parameters at ``p``) with ``overrides`` applied."""
        x = self._x_start.copy()
        if p is not None:
            index = {n: i for i, n in enumerate(self.p_names)}
            derived = self.derived_values(p) if any(q in self.derived for _, q in self._start_params) else {}
            for i, q in self._start_params:
                if q in index:
                    x[i] = float(p[index[q]])
                elif q in derived:
                    x[i] = derived[q]
        index = {n: i for i, n in enumerate(self.x_names)}
        if overrides is None:
            overrides = {}
        if not isinstance(overrides, Mapping):
            raise InputError(
                "x0",
                f"expected a mapping {{state name: start value}}, got {type(overrides).__name__}; states are: "
                + ", ".join(self.x_names[:20])
                + (" ..." if len(self.x_names) > 20 else ""),
            )
        for name, value in overrides.items():
            if name not in index:
                raise unknown_name("state", name, index)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise InputError(
                    name, f"start value must be a number in {self.x_signals[index[name]].unit}, got {value!r}"
                ) from None
            if not np.isfinite(v):
                raise InputError(name, f"start value must be finite, got {value!r}")
            x[index[name]] = v
        return x

    @property
    def x_start(self) -> np.ndarray:
        """Declared start state at the default parameters (physical)."""
        return self.start_state(p=self.p_default)

    def index(self, kind: str, name: str) -> int:
        """Position of ``name`` in the vector ``kind`` ('x', 'z', 'p', 'u' or 'y')."""
        names = {"x": self.x_names, "z": self.z_names, "p": self.p_names, "u": self.u_names, "y": self.y_names}[kind]
        try:
            return names.index(name)
        except ValueError:
            raise unknown_name(
                {"x": "state", "z": "algebraic variable", "p": "parameter", "u": "input", "y": "signal"}[kind],
                name,
                names,
            ) from None

    # ================================================================ variants and cache
    def variant(
        self,
        *,
        add: Sequence[Block | Composite] = (),
        connect: Iterable[tuple[str, str]] = (),
        disconnect: Iterable[tuple[str, str]] = (),
        external: Iterable[str] = (),
        freeze: Iterable[str] = (),
        derived: Mapping[str, Callable] | None = None,
        name: str | None = None,
    ) -> System:
        """A new system from this one's description with blocks added, connections changed or quantities frozen.

        ``disconnect`` names connections given to this system (not those
        inside composites); each must exist.
        """
        spec = self._spec
        drop = set()
        for c in disconnect:
            a, b = c
            if (a, b) in spec["connections"]:
                drop.add((a, b))
            elif (b, a) in spec["connections"]:  # a connection has no direction for flanges and power ports
                drop.add((b, a))
            else:
                raise InputError(f"{a} -> {b}", "is not a connection of the system; nothing to disconnect")
        conns = [c for c in spec["connections"] if c not in drop] + [tuple(c) for c in connect]
        d = dict(spec["derived"]) | dict(derived or {})
        return System(
            spec["blocks"] + list(add),
            conns,
            external=spec["external"] + list(external),
            derived=d,
            freeze=spec["freeze"] + list(freeze),
            name=name or self.name,
        )

    def cached(self, key, factory: Callable):
        """The object cached under ``key`` (built by ``factory()`` on first use): integrators, compiled runs, variants."""
        if key not in self._cache:
            self._cache[key] = factory()
        return self._cache[key]

    def cached_keys(self) -> list:
        """The keys of what :meth:`cached` holds (what has been built for this system so far)."""
        return list(self._cache)

    # ================================================================ CasADi functions
    @property
    def dae(self) -> dict:
        """The DAE dict for :func:`casadi.integrator` (scaled x and z)."""
        d = {"t": self.t, "x": self.x, "p": self.p, "u": self.u, "ode": self.ode}
        if self.z.numel():
            d["z"] = self.z
            d["alg"] = self.alg
        return d

    @property
    def output_function(self) -> ca.Function:
        """``y = h(t, x_scaled, z_scaled, p, u)``."""
        return self.cached(
            "output_function",
            lambda: ca.Function(
                "outputs", [self.t, self.x, self.z, self.p, self.u], [self.y], ["t", "x", "z", "p", "u"], ["y"]
            ),
        )

    @property
    def residual_function(self) -> ca.Function:
        """``(dx_scaled/dt, g) = (f, g)(t, x_scaled, z_scaled, p, u)``."""
        return self.cached(
            "residual_function",
            lambda: ca.Function(
                "dae",
                [self.t, self.x, self.z, self.p, self.u],
                [self.ode, self.alg],
                ["t", "x", "z", "p", "u"],
                ["ode", "alg"],
            ),
        )

    @property
    def ode_dae(self) -> dict:
        """The DAE with its algebraic variables eliminated, for ODE solvers (CVODES, RK4).

        Possible when the algebraic residuals are linear in ``z`` (constraint
        forces of rigid gears are): ``z = -G_z^{-1} g(z=0)``.

        Raises
        ------
        InputError
            If ``g`` is nonlinear in ``z``.
        """
        return self.cached("ode_dae", self._ode_dae)

    def _ode_dae(self) -> dict:
        if not self.z.numel():
            return self.dae
        Jz = ca.jacobian(self.alg, self.z)
        if ca.depends_on(Jz, self.z):
            raise InputError(
                "solver",
                "the algebraic equations are nonlinear in z, so they cannot be eliminated for an "
                "ODE solver; use solver='idas'",
            )
        g0 = ca.substitute(self.alg, self.z, ca.DM.zeros(self.z.shape))
        z_expr = -ca.solve(Jz, g0)
        ode = ca.substitute(self.ode, self.z, z_expr)
        return {"t": self.t, "x": self.x, "p": self.p, "u": self.u, "ode": ode, "z_of_x": z_expr}

    def consistent_z(self, t: float, x_scaled, p, u, z_guess=None) -> np.ndarray:
        """Scaled algebraic variables that satisfy ``g = 0`` at the given point."""
        if not self.z.numel():
            return np.zeros(0)

        def solver():
            g = ca.Function("g", [self.z, ca.vertcat(self.t, self.x, self.p, self.u)], [self.alg])
            return ca.rootfinder("consistent_z", "newton", g, {"abstol": 1e-12, "max_iter": 50})

        guess = self.z_start / self.z_scale if z_guess is None else z_guess
        arg = np.concatenate([[t], np.ravel(x_scaled), np.ravel(p), np.ravel(u)])
        return np.asarray(self.cached("consistent_z", solver)(guess, arg)).ravel()

    def __repr__(self):
        return (
            f"System({self.name!r}: {len(self.blocks)} blocks, nx={self.x.numel()}, nz={self.z.numel()}, "
            f"np={self.p.numel()}, nu={self.u.numel()}, ny={self.y.numel()})"
        )


class _Lookup(Mapping):
    def __init__(self, kind: str, d: Mapping):
        self._kind, self._d = kind, d

    def __getitem__(self, key):
        try:
            return self._d[key]
        except KeyError:
            raise unknown_name(self._kind, key, self._d) from None

    def __iter__(self):
        return iter(self._d)

    def __len__(self):
        return len(self._d)


def _sum(items: list):
    """Left-to-right sum (keeps the order in which torques and sources are listed)."""
    total = items[0]
    for v in items[1:]:
        total = total + v
    return total


class _Graph:
    """Placeholders of the assembly (inputs, flange quantities, exported ports) and their definitions.

    Every placeholder is a fresh symbol; its definition is an expression that
    may hold other placeholders. :meth:`resolver` orders them by their
    dependencies (Kahn's algorithm) and substitutes each once, so the cost
    is linear in the size of the system; a cycle is an algebraic loop.
    """

    def __init__(self):
        self.symbols: dict[str, ca.MX] = {}
        self.definitions: dict[str, ca.MX] = {}

    def symbol(self, name: str) -> ca.MX:
        if name not in self.symbols:
            self.symbols[name] = ca.MX.sym(f"placeholder[{len(self.symbols)}]")
        return self.symbols[name]

    def define(self, name: str, expr, *, replace: bool = False) -> None:
        self.symbol(name)
        if name in self.definitions and not replace:
            raise InputError(name, "defined twice (internal)")
        self.definitions[name] = expr

    def resolver(self) -> Callable[[list], list]:
        """A function that substitutes every placeholder in lists of expressions.

        Raises
        ------
        InputError
            ``connections``, naming the signals of an algebraic loop.
        """
        by_sym = {sym.name(): name for name, sym in self.symbols.items()}
        undefined = [n for n in self.symbols if n not in self.definitions]
        if undefined:
            raise InputError(undefined[0], "nothing defines this signal (internal)")
        deps = {
            n: sorted({by_sym[v.name()] for v in ca.symvar(e) if v.name() in by_sym}) if isinstance(e, ca.MX) else []
            for n, e in self.definitions.items()
        }
        resolved: dict[str, ca.MX] = {}
        for n in _topological(deps):
            e, d = self.definitions[n], deps[n]
            resolved[n] = ca.substitute([e], [self.symbols[m] for m in d], [resolved[m] for m in d])[0] if d else e
        self.resolved = resolved
        names = list(resolved)
        syms, vals = [self.symbols[n] for n in names], [resolved[n] for n in names]

        def finish(groups: list) -> list:
            out = []
            for items in groups:
                v = ca.vertcat(*items) if items else ca.MX(0, 1)
                out.append(ca.substitute([v], syms, vals)[0] if names and items else v)
            return out

        return finish


def _topological(deps: dict[str, list[str]]) -> list[str]:
    """Kahn's algorithm; a cycle raises an error naming its members."""
    indeg = {n: 0 for n in deps}
    users: dict[str, list[str]] = {n: [] for n in deps}
    for n, ds in deps.items():
        for d in ds:
            indeg[n] += 1
            users[d].append(n)
    ready = [n for n in deps if indeg[n] == 0]
    order = []
    while ready:
        n = ready.pop()
        order.append(n)
        for m in users[n]:
            indeg[m] -= 1
            if indeg[m] == 0:
                ready.append(m)
    if len(order) < len(deps):
        left = {n for n in deps if indeg[n] > 0}
        cycle = _find_cycle({n: [d for d in deps[n] if d in left] for n in left})
        raise InputError(
            "connections",
            f"algebraic loop through {cycle}: each depends on the next without passing a "
            "state or an algebraic variable; break it with a state (a filter, a delay) or "
            "an algebraic variable",
        )
    return order


def _find_cycle(graph: dict[str, list[str]]) -> list[str]:
    """One cycle of a graph in which every node has a successor."""
    node = sorted(graph)[0]
    path: list[str] = []
    seen: dict[str, int] = {}
    while node not in seen:
        seen[node] = len(path)
        path.append(node)
        node = sorted(graph[node])[0]
    return path[seen[node] :] + [node]
