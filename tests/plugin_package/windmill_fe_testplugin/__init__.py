"""A third-party plugin of windmill_fe, written against the documented protocols only
(docs/extending.md): a point-on-plane unilateral contact element."""
