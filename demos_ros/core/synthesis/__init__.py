"""Motion synthesis in a perceived scene: elevation graph, routes and goals (DEMOS §3.3-3.4)."""
