"""LIGGGHTS split-bottom cases: definitions, Jinja2 templates and the runner."""
