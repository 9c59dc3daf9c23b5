"""Route search: the heading-aware lattice, the roadmap, the paper's insertion search and the
route pipeline that turns a path into a minimum-time, collision-free trajectory."""

from planner.search.lower_bound import LowerBound, lower_bound
from planner.search.route import RouteResult, RouteSettings, plan_route

__all__ = ["LowerBound", "RouteResult", "RouteSettings", "lower_bound", "plan_route"]
