"""drill_sim: real-time finite-element drillstring simulator."""
