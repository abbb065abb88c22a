"""Collisions: exact distances between convex shapes (:mod:`.distance`), the robot's shapes at a
configuration (:mod:`.model`), and the check every planned motion passes (:mod:`.check`)."""
