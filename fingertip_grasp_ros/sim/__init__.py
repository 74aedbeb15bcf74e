"""The simulated world the planner is tested in: built-in objects and a virtual depth sensor."""
