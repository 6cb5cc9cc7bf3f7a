"""Independent geometrically exact references for appell's flexible links, and the histories they produced.

Each module here runs a reference code (Exudyn, the ``validate`` extra) on one
family of cases and stores its converged histories as JSON next to itself, so
that the tests compare appell against them without the reference installed.
"""
