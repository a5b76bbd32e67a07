"""reach: a learned, neurally plausible reaching planner (Mahoor, MacLennan, McBride).

``reach.shared`` is the functional core (no Zenoh, no files), ``reach.services`` the services
that run it over Zenoh, ``reach.client`` a small client of the running services (notebooks, the CLI).
"""

__version__ = "0.1.0"
