"""Options of the mission loop (the re-planning mechanism of paper Fig. 4, 7)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from uuvplan.errors import ScenarioError

LEG_TIME_ESTIMATES = ("distance", "land", "current", "flyable")


@dataclass(frozen=True)
class MissionOptions:
    """How the mission loop plans, watches and re-plans.

    Parameters
    ----------
    global_method, local_method : str
        Planner names for the base layer (``de``, ``de-ls``, ``exact``) and the
        inner layer (``de``, ``graph``).
    leg_time_estimate : str
        How the base layer estimates leg times ``T_ij``: ``distance`` (paper
        eq. 8: straight 3-D distance / speed), ``land`` (shortest water-only
        route around land / speed), ``current`` (``land`` corrected by the
        current along the straight leg at planning time) or ``flyable`` (the
        default: the fastest route over water the vehicle can fly in the
        current known at planning time, within its sway limit; see
        :mod:`uuvplan.mission.estimates`).
    concurrent : bool
        Run the base layer in a worker thread while the vehicle executes a leg
        (paper Sec. III-C): it re-plans from the leg's target with the time the
        inner layer predicts, and the result is used at once when the leg ends
        no later than predicted.
    charge_compute_time : bool
        Subtract the planning time that blocks the vehicle from the battery
        time ``T_M`` (on a real vehicle thinking costs battery).  Makes results
        depend on the machine's speed, so it is off by default.
    exact_reference : bool
        Solve each global route problem exactly too (when it has at most
        ``exact_max_stations`` open stations) and record the DE plan's gap.
    exact_max_stations : int
        Size limit for ``exact_reference``.
    exact_time_limit : float
        Time limit of each exact solve [s].
    reserve : float or None
        Time [s] kept in hand when planning routes; ``None`` takes the
        scenario's value.
    capture_radius : float or None
        Distance [m] within which a station counts as visited; ``None`` takes
        the scenario's value.
    check_interval : float
        Mission time [s] between two looks at the sensed environment during a
        leg.
    sonar_interval : float
        Between two checks the sonar scans every this many seconds [s].  A
        moving obstacle that the last look had not sensed (it came into range,
        or appeared) and that meets the path ahead before the next check could
        react (within ``check_interval``) calls the check at once.  ``inf``:
        no scans, checks only every ``check_interval`` (the paper's loop).
    current_change_threshold : float
        Relative change of the predicted remaining leg time (current estimate
        now versus at planning) that triggers a local refinement.
    drift_threshold : float
        Relative change of the remaining route time caused by station drift
        that triggers a global re-plan.
    spare_time_fraction : float
        Re-plan when the remaining route leaves more than this fraction of
        the remaining battery time unused (legs went faster than expected),
        so the route grows again; the paper's ``T_R`` approaches ``T_M``.
    late_tolerance : float
        A leg counts as late when ``T_p > (1 + late_tolerance) T_ij`` (the
        paper's trigger is ``T_p > T_ij``: tolerance 0).
    obstacle_horizon : float
        Look-ahead [s]: a predicted obstacle contact sooner than this makes
        the vehicle refine its path (later contacts are re-checked as the
        vehicle comes closer and the prediction sharpens).
    goal_zone : float
        Radius [m] around the target in which predicted obstacle contacts do
        not trigger refinements (no path can avoid an obstacle that covers the
        target; the truth check still records real collisions).
    max_refinements_per_leg : int
        Upper bound on local refinements in one leg.
    target_move_fraction : float
        A drifting target triggers a refinement when it moved from the path's
        end by more than the capture radius and more than this fraction of
        the remaining path length.
    approach_distance : float
        A final approach to a station that drifted (the vehicle missed it by
        more than the capture radius) shorter than this [m] flies the straight
        segment when that is feasible, instead of a new B-spline.
    home_check_factor : float
        Once the remaining battery time is within this factor of the estimated
        way home, the inner layer plans the way home after every station and
        its predicted time corrects the legs into the goal.
    learn_leg_times : bool
        Correct the leg-time model by the ratio of actual to estimated leg
        times observed so far (never below 1).
    leg_time_quantile : float
        Which quantile of the observed ratios is the correction (0.5: the
        median; higher is more cautious and leaves more time unused).
    retry_after : float
        A station left because no path within the limits was found, or whose
        leg was abandoned (the track lost again and again), may be planned
        again this many seconds [s] later: the time-varying current that
        stopped the vehicle changes (``inf``: never, the station is given up).
        Each further failure of the same station doubles the wait, up to four
        times ``retry_after``.  While every open station waits out such a block
        the vehicle holds station (``goal_wait`` seconds at a time) rather than
        fly home with its battery unused.
    goal_wait : float
        When no plan to the goal keeps within the vehicle's limits, the vehicle
        holds station for this long [s] and plans again (the time-varying
        current may open a way), as long as it can hold in the current it
        knows and the battery still covers the best plan's time, corrected,
        plus the reserve after the wait; then it flies the best plan it has
        (``inf``: never wait).  Also the longest single hold while every open
        station is blocked (``retry_after``).
    global_params, local_params : dict
        Extra planner parameters passed through to the planners.
    """

    global_method: str = "de"
    local_method: str = "de"
    leg_time_estimate: str = "flyable"
    concurrent: bool = False
    charge_compute_time: bool = False
    exact_reference: bool = False
    exact_max_stations: int = 30
    exact_time_limit: float = 10.0
    reserve: float | None = None
    capture_radius: float | None = None
    check_interval: float = 120.0
    sonar_interval: float = 10.0
    current_change_threshold: float = 0.10
    drift_threshold: float = 0.05
    late_tolerance: float = 0.0
    spare_time_fraction: float = 0.05
    obstacle_horizon: float = 600.0
    retry_after: float = 1800.0
    goal_wait: float = 600.0
    goal_zone: float = 150.0
    max_refinements_per_leg: int = 6
    target_move_fraction: float = 0.2
    approach_distance: float = 400.0
    home_check_factor: float = 3.0
    learn_leg_times: bool = True
    leg_time_quantile: float = 0.75
    global_params: dict[str, Any] = field(default_factory=dict)
    local_params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.leg_time_estimate not in LEG_TIME_ESTIMATES:
            raise ScenarioError(
                f"leg_time_estimate: {self.leg_time_estimate!r} is not one of {', '.join(LEG_TIME_ESTIMATES)}"
            )
        for name in ("check_interval", "sonar_interval", "exact_time_limit", "obstacle_horizon", "retry_after",
                     "goal_wait"):
            if not getattr(self, name) > 0:
                raise ScenarioError(f"{name}: must be > 0 s, got {getattr(self, name)}")
        for name in ("current_change_threshold", "drift_threshold", "late_tolerance", "target_move_fraction",
                     "spare_time_fraction"):
            if not getattr(self, name) >= 0:
                raise ScenarioError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if self.reserve is not None and not self.reserve >= 0:
            raise ScenarioError(f"reserve: must be >= 0 s, got {self.reserve}")
        if self.capture_radius is not None and not self.capture_radius > 0:
            raise ScenarioError(f"capture_radius: must be > 0 m, got {self.capture_radius}")
        if not 0.0 <= self.leg_time_quantile <= 1.0:
            raise ScenarioError(f"leg_time_quantile: must be in [0, 1], got {self.leg_time_quantile}")
        if self.max_refinements_per_leg < 0:
            raise ScenarioError("max_refinements_per_leg: must be >= 0")

    def replace(self, **changes: Any) -> MissionOptions:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return asdict(self)
