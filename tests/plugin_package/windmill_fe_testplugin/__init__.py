"""A tiny third-party package for windmill_fe's tests: extensions registered through entry points."""
