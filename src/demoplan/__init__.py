"""demoplan: teach a cobot an action by showing it once; an automated planner does the rest."""

__version__ = "0.1.0"
