"""Independent reference integrations of the sources' own equations.

Nothing in this package imports MuJoCo or any of mjarm's MuJoCo-side physics (models, actuators,
controllers): each module re-implements its source's program from the printed equations and
listings, in the source's own units, so that agreement with the MuJoCo path is evidence and not
a tautology.
"""
