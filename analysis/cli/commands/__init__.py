"""One module per ``splitbottom`` command; each defines ``register(subparsers)``."""
