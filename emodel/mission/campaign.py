"""One pack, several missions: a campaign (issue 11 s.3).

A campaign is one Pyomo model with one block per mission and one shared
design: the cell (the campaign's aircraft, fixed per campaign), NS and NP.
Each mission keeps its own trajectory::

    campaign = Campaign(emodel.load_aircraft("bwb6"), name="range_with_climb")
    cruise = campaign.add("max_range", nfe=30)
    climb = campaign.add("climb", nfe=30)
    campaign.constrain("climb_time", climb.last.tf <= 120.0)      # s: a requirement on another mission
    campaign.optimize("max_range")                                # that mission's own objective and sense
    result = campaign.solve()        # or emodel.studies.campaign_design.integer_target(campaign) for integer NS, NP

Formulation.  Each mission is built and discretised as it would be alone;
its model becomes the block ``campaign.model.<name>`` (moved, not cloned, so
the Mission object, its phases and its ``Result`` keep working on the
block), its own objective is deactivated, and its NS, NP are tied to the
campaign's shared NS, NP by the equality constraints ``ties`` (their bounds
stay the design box).  The campaign holds its shared NS, NP exactly as a
mission holds its own (equal bounds: ``fix_topology``), so relaxed, fixed and
branch-and-bound solves share one translation.  The objective is one of

- ``optimize(name)``: one mission's own objective, in its own sense;
- ``weighted(weights, reference=...)``: minimise sum_i w_i l_i, the weighted
  sum of normalised losses l_i = (f_i - r_i) / |r_i| for a minimised f_i and
  (r_i - f_i) / |r_i| for a maximised one, r_i the mission's reference (by
  default its own integer optimum over the box; 0 when a design is optimal for
  every mission);
- ``minimize(expr)`` / ``maximize(expr)``: any expression on the blocks.

``constrain(name, relation)`` adds a requirement (a relation on any block's
quantities); ``bound(name, value)`` bounds one mission's objective (the
epsilon constraint of a Pareto front, a mutable Param so that moving it costs
no new translation).
"""
from __future__ import annotations

import contextlib
import time
from pathlib import Path

from pyomo.core.expr.visitor import identify_variables

from emodel import pyo
from emodel.components.base import unit_text
from emodel.components.pack import declare_topology
from emodel.mission import diagnose
from emodel.mission.mission import EXCURSIONS_M, IPOPT_OPTIONS, Mission, Objective, _check_finite, _is_relation
from emodel.mission.phase import MissionError, _identifier, finite
from emodel.mission.problem import Answer, Problem, Start
from emodel.mission.result import _STATUS, Result

DESIGN, COUPLED = "the shared design", "several missions"
CAMPAIGN_BLOCK = "campaign_constraints"   # the block of a mission that holds the requirements on it alone


class CampaignError(MissionError):
    """A campaign stated wrongly (the message names the mission or the argument)."""


class Campaign(Problem):
    """Several missions sharing one pack design (see the module docstring).  The shared design is held,
    freed and read exactly as a mission holds its own, and a campaign's warm start is every variable's
    value, as a mission's is (emodel.mission.problem.Problem)."""

    def __init__(self, aircraft, *, name="campaign", NS=None, NP=None, esc_model=None, solver=None):
        from emodel.params import Aircraft

        if not isinstance(aircraft, Aircraft):
            raise TypeError(f"aircraft must be an emodel.params.Aircraft (emodel.load_aircraft), "
                            f"got {type(aircraft).__name__}")
        self.aircraft = aircraft.with_esc_model(esc_model)   # None: the aircraft's; one pack, one ESC model
        self.model = m = pyo.ConcreteModel(name=name)
        declare_topology(m, aircraft.design)   # the shared NS, NP
        m.ties = pyo.ConstraintList(doc="each mission's NS and NP equal the shared design")
        m.requirements = pyo.Block(doc="requirements on the missions (campaign.constrain)")
        m.weight = pyo.Param(pyo.Any, mutable=True, within=pyo.Any, initialize={}, doc="weights of the normalised losses")
        m.reference = pyo.Param(pyo.Any, mutable=True, within=pyo.Any, initialize={}, doc="reference value r_i of each objective")
        m.epsilon = pyo.Param(pyo.Any, mutable=True, within=pyo.Any, initialize={}, doc="bounds on the missions' objectives")
        m.dual = pyo.Suffix(direction=pyo.Suffix.IMPORT)
        self.missions: dict[str, Mission] = {}
        self.use_solver(solver)   # the backend and IPOPT options of its solves, its missions' too
        self._objectives: dict = {}           # mission name -> its own (deactivated) Objective
        self.recipes: dict = {}               # mission name -> (source, build options), to build it again
        self._requirements: dict = {}         # name -> (relation, label, home: a mission, DESIGN or COUPLED)
        self._bounds: dict = {}               # mission name -> its objective's epsilon constraint
        self.objective_info: Objective | None = None
        self.weighting: dict | None = None    # {name: weight} of a weighted objective
        self.primary: str | None = None       # the mission optimised by optimize()
        self._calls: list = []                # (method, args, kwargs) of the requirements and objective, for remesh
        self.source = name
        if NS is not None or NP is not None:
            self.fix_topology(NS=NS, NP=NP)

    @classmethod
    def of_mission(cls, ms) -> "Campaign":
        """A campaign of the one mission ``ms`` (its block and the campaign named after it), optimising
        the mission's own objective (same label, sense, units)."""
        campaign = cls(ms.aircraft, name=_stem(ms.source or ms.model.name), solver=ms.solver)
        name = campaign.model.name
        campaign.add(ms, name=name)
        campaign.optimize(name)
        campaign.source = ms.source
        return campaign

    def use_solver(self, settings=None, *, backend=None, options=None):
        """Problem.use_solver, for the campaign and each of its missions (also those added later)."""
        super().use_solver(settings, backend=backend, options=options)
        for ms in self.missions.values():
            ms.use_solver(self.solver)
        return self

    # -- composition ----------------------------------------------------------------------
    def add(self, mission, *, name=None, nfe=None, scheme=None, ncp=None, dynamic=False, **options) -> Mission:
        """Add a mission: a ready mission's name, a mission file's path or a Mission built for this
        campaign's aircraft (not solved alone afterwards: the campaign solves it).  ``name`` names its
        block (default: the mission's name); ``nfe``, ``scheme``, ``ncp`` set its mesh."""
        from emodel.mission.library import build_mission, locate

        if isinstance(mission, Mission):
            ms = mission
        else:
            mission = locate(mission)   # in a campaign file: the file beside it, which workers rebuild
            ms = build_mission(mission, self.aircraft, dynamic=dynamic, nfe=nfe, scheme=scheme, ncp=ncp, **options)
        if ms.aircraft.esc_model != self.aircraft.esc_model:
            raise CampaignError(f"mission {ms.model.name!r} uses the {ms.aircraft.esc_model!r} ESC model, the "
                                f"campaign the {self.aircraft.esc_model!r} one; one pack has one ESC model")
        if isinstance(mission, Mission):
            if ms.aircraft != self.aircraft:
                raise CampaignError(f"mission {ms.model.name!r} is built for another aircraft or cell than the "
                                    f"campaign's ({self.aircraft.name}, cell {self.aircraft.cell.name}); build it "
                                    "with the campaign's aircraft")
            if nfe is not None or scheme is not None or ncp is not None:
                ms.set_transcription(nfe=nfe, scheme=scheme, ncp=ncp)
        if ms.model.parent_block() is not None:
            raise CampaignError(f"mission {ms.model.name!r} already belongs to a campaign")
        name = _identifier(name or _stem(ms.source or ms.model.name), "campaign mission name")
        if name in self.missions or self.model.component(name) is not None:
            raise CampaignError(f"the campaign already has a component named {name!r}; give add(..., name=...)")
        self._attach(ms, name)
        if not isinstance(mission, Mission):
            self.recipes[name] = (mission, {"dynamic": dynamic, **options})
        return ms

    def _attach(self, ms, name):
        """Mission ``ms`` as block ``name``: its objective off, its NS, NP tied to the shared design."""
        ms.use_solver(self.solver)   # one campaign, one way of solving (use_solver)
        ms.discretize()
        objective = ms.objective
        objective.deactivate()
        ms.free_topology()
        self.model.add_component(name, ms.model)
        for own, shared in ((ms.NS, self.model.NS), (ms.NP, self.model.NP)):
            own.set_value(pyo.value(shared))
            self.model.ties.add(own == shared)
        self.missions[name] = ms
        self._objectives[name] = objective

    def constrain(self, name, relation, *, label=None):
        """A requirement: a Pyomo relation on the missions' quantities (e.g. ``climb.last.tf <= 120``,
        in the quantities' SI units); ``label`` names it in reports (default: the relation).

        A requirement on one mission's quantities lives in that mission's block (so the mission's own
        solve at a fixed design sees it); one on the shared design alone, or across missions, lives on
        the campaign model (the latter makes the campaign's fixed-design solves joint)."""
        from emodel.mission.describe import readable

        _identifier(name, "requirement name")
        if name in self._requirements:
            raise CampaignError(f"the campaign already has a requirement named {name!r}")
        if not _is_relation(relation):
            raise CampaignError(f"constrain({name!r}): expected a relation such as `climb.last.tf <= 120.0`, "
                                f"got {type(relation).__name__} {relation!s:.80}")
        _check_finite(relation, f"constrain({name!r})")
        self._calls.append(("constrain", (name, relation), {"label": label}))
        home = self._home(relation)
        constraint = self._place(name, relation, home, self.model.requirements)
        self._requirements[name] = (relation, label or readable(relation, strip=f"{self.model.name}."), home)
        return constraint

    def _home(self, relation):
        """The mission whose block holds every variable of ``relation``; DESIGN if it reads only the shared
        NS, NP; COUPLED if it reads several missions (or the shared design and a mission)."""
        homes = set()
        for var in identify_variables(relation, include_fixed=True):
            block = var.parent_block()
            while block is not None and block.parent_block() is not self.model and block is not self.model:
                block = block.parent_block()
            homes.add(DESIGN if block is self.model else next(
                (n for n, ms in self.missions.items() if ms.model is block), COUPLED))
        if len(homes) == 1:
            return homes.pop()
        return COUPLED

    def _place(self, name, relation, home, campaign_block):
        if home in self.missions:
            block = self.missions[home].model.component(CAMPAIGN_BLOCK)
            if block is None:
                self.missions[home].model.add_component(CAMPAIGN_BLOCK, pyo.Block(
                    doc="the campaign's requirements and bounds on this mission"))
                block = self.missions[home].model.component(CAMPAIGN_BLOCK)
        else:
            block = campaign_block
        block.add_component(name, pyo.Constraint(expr=relation))
        return block.component(name)

    def own_objective(self, name):
        """A context in which mission ``name``'s own objective is active (the campaign deactivates it),
        for a solve of that mission alone: ``with campaign.own_objective(name): ms.solve(...)``."""
        self._mission(name)
        return _own_objective(self, name)

    def requirements_on(self, name) -> list[tuple[str, object]]:
        """(name, relation) of the requirements that live in mission ``name``'s block (on its quantities
        alone), in the order they were stated."""
        self._mission(name)
        return [(req, relation) for req, (relation, _, home) in self._requirements.items() if home == name]

    @property
    def decomposes(self) -> bool:
        """True when a fixed-design solve splits into each mission's own solve: the objective is one
        mission's own or a weighted sum of them, and no requirement couples two missions."""
        return (self.primary is not None or self.weighting is not None) and not any(
            home == COUPLED for _, _, home in self._requirements.values())

    def _mission(self, name) -> Mission:
        if name not in self.missions:
            raise CampaignError(f"the campaign has no mission {name!r}; its missions: "
                                f"{', '.join(self.missions) or 'none (campaign.add(...) first)'}")
        return self.missions[name]

    # -- the objective ----------------------------------------------------------------------------
    def optimize(self, name):
        """Optimise one mission's own objective (its label, sense and units)."""
        ms = self._mission(name)
        self._calls.append(("optimize", (name,), {}))
        info = ms.objective_info
        self.primary, self.weighting = name, None
        label = info.label if len(self.missions) == 1 else f"{info.label} ({name})"
        return self._set_objective(self._objectives[name].expr, ms.model.objective_value, info.sense,
                                   Objective(label, info.sense, info.units))

    def weighted(self, weights, *, reference=None):
        """Minimise sum_i w_i l_i over the missions named in ``weights`` ({name: w_i >= 0}), l_i the
        normalised loss against ``reference`` ({name: r_i}; missing ones are set by
        ``emodel.studies.campaign_design.campaign_design``, each mission's own integer optimum)."""
        if not weights:
            raise CampaignError("weighted(): give a weight for at least one mission")
        self._calls.append(("weighted", (dict(weights),), {"reference": dict(reference) if reference else None}))
        terms, values = [], []
        for name, w in weights.items():
            ms = self._mission(name)
            w = finite(w, f"weighted(): the weight of {name!r}")
            if w < 0:
                raise CampaignError(f"weighted(): the weight of {name!r} must be a finite number >= 0, got {w!r}")
            self.model.weight[name] = w
            if reference and name in reference:
                self.set_reference(name, reference[name])
            elif name not in self.model.reference:
                self.model.reference[name] = None
            sign = 1.0 if ms.objective_info.sense == "min" else -1.0
            ref = self.model.reference[name]
            # |r_i| as a Param expression: abs() of a mutable Param stays a parameter of the NLP
            terms.append(self.model.weight[name] * sign * (self._objectives[name].expr - ref) / abs(ref))
            values.append(self.model.weight[name] * sign * (ms.model.objective_value - ref) / abs(ref))
        self.primary, self.weighting = None, {k: float(v) for k, v in weights.items()}
        label = "weighted normalised loss " + " + ".join(f"{w:g} l[{n}]" for n, w in weights.items())
        return self._set_objective(sum(terms), sum(values), "min", Objective(label, "min", "-"))

    def set_reference(self, name, value):
        """The reference r_i of mission ``name``'s normalised loss (a nonzero number in its units)."""
        self._mission(name)
        value = finite(value, f"the reference of {name!r}")
        if value == 0:
            raise CampaignError(f"the reference of {name!r} must be a finite nonzero number, got {value!r}")
        self._calls.append(("set_reference", (name, value), {}))
        self.model.reference[name] = value

    def minimize(self, expr, *, label=None):
        """Minimise an expression on the missions' quantities."""
        return self._free_objective(expr, "min", label)

    def maximize(self, expr, *, label=None):
        """Maximise an expression on the missions' quantities."""
        return self._free_objective(expr, "max", label)

    def _free_objective(self, expr, sense, label):
        from emodel.mission.describe import readable

        _check_finite(expr, "the objective")
        self._calls.append(("maximize" if sense == "max" else "minimize", (expr,), {"label": label}))
        self.primary, self.weighting = None, None
        try:
            units = unit_text(expr)
        except Exception:  # pint: terms of different dimensions
            raise CampaignError(f"the objective {expr!s:.100} adds terms of different units") from None
        return self._set_objective(expr, expr, sense, Objective(label or readable(expr), sense, units))

    def _set_objective(self, expr, value, sense, info):
        m = self.model
        for component in ("objective", "objective_value"):
            if m.component(component) is not None:
                m.del_component(component)
        m.objective_value = pyo.Expression(expr=value, doc="the campaign's objective without smoothing penalties")
        m.objective = pyo.Objective(expr=expr, sense=pyo.minimize if sense == "min" else pyo.maximize)
        self.objective_info = info
        return m.objective

    @property
    def objective_value(self):
        self._need_objective()
        return self.model.objective_value

    @property
    def sense(self) -> str:
        self._need_objective()
        return self.objective_info.sense

    def _need_objective(self):
        if self.objective_info is None:
            raise CampaignError("the campaign has no objective: campaign.optimize(name), "
                                "campaign.weighted({...}) or campaign.minimize/maximize(expr)")

    # -- epsilon constraints ----------------------------------------------------------------------
    def bound(self, name, value):
        """Hold mission ``name``'s objective at or better than ``value`` (<= for a minimised one, >= for
        a maximised one); ``None`` lifts the bound."""
        ms = self._mission(name)
        self._calls.append(("bound", (name, value), {}))
        constraint = self._bounds.get(name)
        if value is None:
            if constraint is not None:
                constraint.deactivate()
            return None
        self.model.epsilon[name] = finite(value, f"the bound on {name!r}'s objective")
        if constraint is None:
            eps = self.model.epsilon[name]
            f = ms.model.objective_value   # without smoothing penalties: what the report shows
            relation = f <= eps if ms.objective_info.sense == "min" else f >= eps
            constraint = self._bounds[name] = self._place(f"objective_bound_{name}", relation, name, None)
        constraint.activate()
        return constraint

    # -- another mesh ------------------------------------------------------------------------------------
    def remesh(self, points) -> "Campaign":
        """The same campaign with its missions on other meshes, started from its current values: ``points``
        maps a mission's name to {phase: element boundaries} (``Mission.remesh``; a mission or phase not
        named keeps its mesh).  Every requirement, bound, reference and objective stated through the
        campaign API is stated again on the new missions; the shared design keeps its value and bounds."""
        unknown = set(points) - set(self.missions)
        if unknown:
            raise CampaignError(f"remesh: no mission named {', '.join(sorted(unknown))}; missions: "
                                f"{', '.join(self.missions)}")
        twin = Campaign(self.aircraft, name=self.model.name, solver=self.solver)
        twin.source, twin.recipes = self.source, dict(self.recipes)
        for name, ms in self.missions.items():
            # attached as it was added (its aircraft may be the campaign's with a mission's own changes)
            twin._attach(ms._remesh(points.get(name, {}), leave=(CAMPAIGN_BLOCK,)), name)
        for method, args, kwargs in self._calls:
            getattr(twin, method)(*(_moved(a, twin.model) for a in args),
                                  **{k: _moved(v, twin.model) for k, v in kwargs.items()})
        twin._calls = list(self._calls)   # (replaying added them again)
        twin._take_design(self)
        return twin

    # -- screening, initialisation, solving -----------------------------------------------------------
    @property
    def steady_start(self):
        """(h0, Q_B0) of the first mission (``Mission.steady_start``); :meth:`screen_point` checks every
        mission at its own start."""
        return next(iter(self.missions.values())).steady_start if self.missions else None

    def screen_point(self, NS, NP) -> str | None:
        """The steady-flight screen of every mission at its own start (MODEL.md s.7): the first reason
        one of them cannot fly at (NS, NP), or None."""
        for name, ms in self.missions.items():
            if ms.steady_start is None:
                continue
            reason = diagnose.screen_point(self.aircraft, NS, NP, *ms.steady_start)
            if reason:
                return f"mission {name}: {reason}"
        return None

    @property
    def default_restarts(self) -> tuple:
        """The altitude excursions (m) :meth:`solve` starts again from: the climb-and-glide second start
        when a mission of the campaign takes one (Mission.default_restarts)."""
        return EXCURSIONS_M if any(ms.default_restarts for ms in self.missions.values()) else ()

    def initialize(self, *, excursion=0.0):
        """Every mission from its steady-state guess at the shared design; ``excursion`` (m) seeds
        the climb-and-glide second start of the missions that take one (Mission.solve)."""
        for ms in self.missions.values():
            for own, shared in ((ms.NS, self.model.NS), (ms.NP, self.model.NP)):
                # IPOPT may leave the shared value a bound_relax_factor outside the box
                own.set_value(min(max(pyo.value(shared), own.lb), own.ub))
            ms.initialize(excursion=excursion if ms.default_restarts else 0.0)

    def solve(self, *, backend=None, options=None, tee=False, initialize=True, screen=True,
              restarts=None, decompose=None, mesh=None, near_start=False) -> "CampaignResult":
        """Solve the campaign and return a :class:`CampaignResult`.

        ``mesh``: 'fixed' (the default for a campaign: its missions' starting meshes, as the studies
        search on them) or 'auto' / MeshSettings: refined until every mission's own checks pass (a
        held design that decomposes: each mission's ``Mission.solve(mesh=...)``; otherwise the joint
        answer, ``emodel.mission.refinement.refine_campaign``, on a remeshed campaign, whose history
        is ``result.mesh_history``).

        With NS, NP free this is one NLP: every block, the ties, the shared design.  With the design
        held and ``decompose`` (default: :attr:`decomposes`), the blocks share nothing, so each mission
        is solved on its own, with its own objective and its requirements, exactly as it would be alone
        (``Mission.solve``, so the same starts give the same local optimum); ``decompose=False`` solves
        the joint NLP instead.

        As :meth:`Mission.solve`: ``screen`` checks steady flight at every mission's start when the
        design is held; ``restarts`` (default: the climb-and-glide second start when a mission takes
        one) re-initialise those missions with altitude excursions, and the best start is kept.
        ``backend``, ``options``: for this solve, laid over the campaign's solver settings
        (:attr:`solver`), which its missions solved one by one use too.  ``near_start``: as for
        :meth:`Mission.solve`.
        """
        from emodel.mission import refinement

        try:
            mesh = refinement.MeshSettings.of("fixed" if mesh is None else mesh)
        except ValueError as exc:
            raise CampaignError(str(exc)) from None
        self._need_objective()
        if not self.missions:
            raise CampaignError("the campaign has no mission: campaign.add(...) first")
        unset = [n for n in (self.weighting or {}) if self.model.reference[n].value is None]
        if unset:
            raise CampaignError(f"weighted(): no reference for {', '.join(unset)}; give reference={{...}} or "
                                "run emodel.campaign_design, which sets each mission's own "
                                "integer optimum")
        t0 = time.perf_counter()
        if screen and self.topology_fixed:
            reason = self.screen_point(pyo.value(self.NS), pyo.value(self.NP))
            if reason is not None:
                return CampaignResult.screened(self, reason, time.perf_counter() - t0)
        if decompose is None:
            decompose = self.decomposes
        settings = self.solver.over(backend=backend, options=options)
        if decompose and self.topology_fixed:
            return self._solve_missions(t0, backend=settings.backend, options=dict(settings.options), tee=tee,
                                        initialize=initialize, restarts=restarts, near_start=near_start, mesh=mesh)
        if initialize:
            self.initialize()
        opts = settings.ipopt_options(IPOPT_OPTIONS, refinement.NEAR_START if near_start else None)
        solver = pyo.SolverFactory("emodel_ipopt")

        def run_once():
            res = solver.solve(self.model, backend=settings.backend, options=opts, tee=tee)
            return Start(res, self.values(), pyo.value(self.model.objective))

        starts = self.best_of_starts(run_once, self.default_restarts if restarts is None else restarts)
        res, iterations, runs = starts.best.res, starts.iterations, starts.runs
        self.load_values(starts.best.values)
        result = CampaignResult.from_solve(self, res, iterations, time.perf_counter() - t0, runs)
        if mesh.adaptive and result.ok:
            with self._solving_with(backend, options):   # the remeshed campaigns solve as this one
                result = refinement.refine_campaign(result, mesh)
        return result

    def _solve_missions(self, t0, **solve_options):
        """The fixed-design solve, one mission at a time (see :meth:`solve`)."""
        NS, NP = pyo.value(self.NS), pyo.value(self.NP)
        broken = [name for name, (_, _, home) in self._requirements.items()
                  if home == DESIGN and not self._holds(self._requirement(name))]
        if broken:
            return CampaignResult(self, "infeasible", "a requirement on the design is not met", 0,
                                  time.perf_counter() - t0, diagnosis=[f"requirement {n} is not met by NS = {NS:g}, "
                                                                       f"NP = {NP:g}" for n in broken])
        results = {}
        for name, ms in self.missions.items():
            ms.fix_topology(NS=NS, NP=NP)
            try:
                with _own_objective(self, name):
                    results[name] = ms.solve(screen=False, **solve_options)
            finally:
                ms.free_topology()   # back in the box, tied to the shared design in the joint NLP
            if not results[name].ok:
                break
        return CampaignResult.from_missions(self, results, time.perf_counter() - t0)

    @staticmethod
    def _holds(constraint, tol=1e-9) -> bool:
        body = pyo.value(constraint.body)
        lo = None if constraint.lower is None else pyo.value(constraint.lower)
        hi = None if constraint.upper is None else pyo.value(constraint.upper)
        scale = max(1.0, abs(lo or 0.0), abs(hi or 0.0))
        return (lo is None or body >= lo - tol * scale) and (hi is None or body <= hi + tol * scale)

    # -- reading a solution -------------------------------------------------------------------------
    def role(self, name) -> str:
        """What mission ``name``'s own objective does in the campaign's objective."""
        if self.primary == name:
            return "optimised"
        if self.weighting and name in self.weighting:
            return f"weighted ({self.weighting[name]:g})"
        return "not optimised: its constraints only (value at the campaign's solution)"

    def _requirement(self, name):
        home = self._requirements[name][2]
        if home in self.missions:
            return self.missions[home].model.campaign_constraints.component(name)
        return self.model.requirements.component(name)

    def requirement_values(self) -> list[dict]:
        """Each requirement at the current values: its label, both sides and whether it holds."""
        rows = []
        for name, (relation, label, home) in self._requirements.items():
            c = self._requirement(name)
            met = self._holds(c, tol=1e-6)
            sides = [pyo.value(arg) for arg in relation.args]
            rows.append({"name": name, "label": label, "sides": sides, "met": bool(met)})
        return rows


def _moved(value, model):
    """A replayed call's argument on ``model``: an expression or component transplanted (by name), any
    other value as it is."""
    from emodel.mission.mission import transplant

    if hasattr(value, "is_expression_type") or hasattr(value, "is_component_type"):
        return transplant(value, model)
    return value


def _stem(text) -> str:
    return Path(str(text)).stem


@contextlib.contextmanager
def _own_objective(campaign, name):
    """Mission ``name``'s own objective active for a moment, so that its Result can read it."""
    objective = campaign._objectives[name]
    objective.activate()
    try:
        yield
    finally:
        objective.deactivate()


class CampaignResult(Answer):
    """The outcome of a campaign solve (emodel.mission.problem.Answer, as a mission's Result):
    ``status``, ``ok``, ``summary`` (objective, NS, NP, each mission's own objective, the
    requirements), ``missions`` (a :class:`Result` per mission, with its trajectory), ``ipopt_runs``;
    ``report()``, ``to_dict()`` (also ``as_dict()``) and ``to_json()``."""

    def __init__(self, campaign, status, message, iterations, seconds, *, ipopt_runs=0, diagnosis=(),
                 screened=False, missions=None):
        self.campaign = campaign
        self.status, self.message = status, message
        self.iterations, self.ipopt_runs, self.solve_seconds = iterations, ipopt_runs, seconds
        self.diagnosis, self.screened = list(diagnosis), screened
        self.missions: dict[str, Result] = missions or {}
        self.mesh_history = None   # a refinement's passes (emodel.mission.refinement.refine_campaign)
        self._values = campaign.values()
        self.summary = self._summary()

    @classmethod
    def from_solve(cls, campaign, res, iterations, seconds, ipopt_runs):
        status = _STATUS.get(res.solver.termination_condition, "failed")
        cdual = campaign.model.dual
        missions = {}
        for name, ms in campaign.missions.items():
            # the block's multipliers into the mission's own suffix (its Result keeps the costates)
            own = ms.model.component("dual")
            if own is not None:
                own.clear()
                for c in ms.model.component_data_objects(pyo.Constraint, active=True, descend_into=True):
                    if c in cdual:
                        own[c] = cdual[c]
            with _own_objective(campaign, name):
                missions[name] = Result.from_solve(ms, res, iterations, seconds, ipopt_runs=ipopt_runs)
        return cls(campaign, status, res.solver.message, iterations, seconds, ipopt_runs=ipopt_runs,
                   diagnosis=[] if status == "optimal" else [f"{n}: {'; '.join(r.diagnosis)}"
                                                            for n, r in missions.items() if r.diagnosis],
                   missions=missions)

    @classmethod
    def from_missions(cls, campaign, results, seconds):
        """From each mission's own solve at a fixed design (the first that failed ends the list)."""
        failed = [(n, r) for n, r in results.items() if not r.ok]
        status, message = (failed[0][1].status, f"mission {failed[0][0]}: {failed[0][1].message}") if failed else (
            "optimal", "every mission solved to a local optimum")
        return cls(campaign, status, message, sum(r.iterations for r in results.values()), seconds,
                   ipopt_runs=sum(r.ipopt_runs for r in results.values()),
                   diagnosis=[f"{n}: {'; '.join(r.diagnosis)}" for n, r in failed if r.diagnosis],
                   missions=results)

    @classmethod
    def screened(cls, campaign, reason, seconds):
        return cls(campaign, "infeasible", "screened by the steady-flight check at t0, not solved", 0, seconds,
                   diagnosis=[reason], screened=True)

    @property
    def problem(self):
        """The Campaign solved (emodel.mission.problem.Answer)."""
        return self.campaign

    def warnings(self) -> list[str]:
        """Every mission's checks that say its answer may not mean what it seems (``Result.warnings``),
        each line prefixed by the mission's name."""
        return [f"{name}: {w}" for name, r in self.missions.items() for w in r.warnings()] if self.ok else []

    def _summary(self) -> dict:
        c = self.campaign
        out = {"status": self.status, "objective": None, "NS": pyo.value(c.NS), "NP": pyo.value(c.NP),
               "missions": {}, "requirements": [], "iterations": self.iterations, "ipopt_runs": self.ipopt_runs,
               "solve_seconds": self.solve_seconds, "message": self.message}
        if self.ok:
            out["objective"] = pyo.value(c.objective_value)
            for name, r in self.missions.items():
                out["missions"][name] = {**r.objective, "role": c.role(name)}
            out["requirements"] = c.requirement_values()
        if self.diagnosis:
            out["diagnosis"] = "; ".join(self.diagnosis)
        return out

    def to_dict(self) -> dict:
        s = self.summary
        return {"campaign": self.campaign.model.name, "aircraft": self.campaign.aircraft.name,
                "cell": self.campaign.aircraft.cell.name, "status": self.status, "NS": s["NS"], "NP": s["NP"],
                "objective": self.objective, "missions": s["missions"], "requirements": s["requirements"],
                "ipopt_runs": self.ipopt_runs, "message": self.message, "diagnosis": s.get("diagnosis")}

    as_dict = to_dict   # the name the studies' JSON used first

    def report(self) -> str:
        s, o = self.summary, self.objective
        head = f"{o['sense']}imise {o['name']} [{o['units']}]"
        lines = [f"campaign {self.campaign.model.name} on {self.campaign.aircraft.name} "
                 f"(cell {self.campaign.aircraft.cell.name}): {head}",
                 f"status      {self.status}" + (f"  ({self.message})" if not self.ok else ""),
                 f"design      NS = {s['NS']:g}, NP = {s['NP']:g}"]
        if self.ok:
            lines.append(f"objective   {s['objective']:.6g} {o['units']}")
            lines += ["", "| mission | its own objective | value | units | role in the campaign |", "|---|---|---|---|---|"]
            for name, mo in s["missions"].items():
                lines.append(f"| {name} | {mo['sense']} {mo['name']} | {mo['value']:.6g} | {mo['units']} | "
                             f"{mo['role']} |")
            if s["requirements"]:
                lines += ["", "| requirement | sides | met |", "|---|---|---|"]
                for r in s["requirements"]:
                    sides = " vs ".join(f"{v:.6g}" for v in r["sides"])
                    lines.append(f"| {r['name']}: {r['label']} | {sides} | {'yes' if r['met'] else 'NO'} |")
        for d in self.diagnosis:
            lines.append(f"binding     {d}")
        return "\n".join(lines)
