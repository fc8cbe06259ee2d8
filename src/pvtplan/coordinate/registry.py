"""The coordinators :func:`pvtplan.coordinate.plan` knows, by name.

Adding a method is a new module with a :class:`~.search.Coordinator` (a
callable ``(domain, options) -> SearchResult``) and one ``register`` line
below. ``reads`` names the options of ``plan()`` the method uses beyond the
deadline (``order``, ``node_limit``): ``plan()`` rejects the others and
records the ones it reads in the plan's settings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

from ..errors import InvalidInput
from .auto import auto
from .cbs import pcbs
from .contract import Domain
from .independent import independent
from .lns import lns
from .pbs import pbs
from .prioritized import prioritized
from .search import Coordinator, SearchOptions, SearchResult

#: Options of plan() a method may read (besides time_limit, which all obey).
OPTIONS: tuple[str, ...] = ("order", "node_limit")


@dataclass(frozen=True)
class Method:
    """A registered coordinator: called like the coordinator itself.

    reads: the options of :data:`OPTIONS` it uses.
    resolves: whether it resolves conflicts (False: remaining conflicts are
        expected, not worth a log line).
    """

    name: str
    run: Coordinator
    reads: frozenset[str] = frozenset()
    resolves: bool = True

    def __call__(self, domain: Domain[Any, Any], options: SearchOptions, /) -> SearchResult[Any]:
        return self.run(domain, options)


#: name -> method; plan() looks methods up here at call time.
COORDINATORS: dict[str, Method] = {}


def register(name: str, run: Coordinator, *, reads: Iterable[str] = (), resolves: bool = True) -> Method:
    """Make ``run`` available to ``plan(method=name)``; replaces a method of the same name."""
    reads = frozenset(reads)
    unknown = sorted(reads - set(OPTIONS))
    if unknown:
        raise InvalidInput(f"method {name!r} reads unknown option(s) {unknown}; known: {OPTIONS}")
    method = Method(name, run, reads, resolves)
    COORDINATORS[name] = method
    return method


register("independent", independent, resolves=False)
register("prior", prioritized, reads=("order",))
register("pcbs", pcbs, reads=("node_limit",))
register("pbs", pbs, reads=("node_limit",))
register("lns", lns, reads=("node_limit",))
register("auto", auto, reads=("node_limit",))
