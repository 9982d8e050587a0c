"""The application layer every front end uses: a person's session with demoplan."""

from demoplan.workbench.bench import ActionView, Fix, RoleView, Workbench
from demoplan.workbench.events import Event, EventKind, EventLog

__all__ = ["ActionView", "Event", "EventKind", "EventLog", "Fix", "RoleView", "Workbench"]
