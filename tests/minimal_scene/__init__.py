"""A minimal scene for the registry's test: one sub-package (this) and one register() line."""
