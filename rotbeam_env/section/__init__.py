"""Cross-section: ply materials, classical lamination theory and the box section's constants.

The first link of the chain section -> fem -> solver: `constants.box_section` and
`constants.direct_section` turn a laminate and a geometry (or given stiffnesses) into the
section constants J (EA, EI, GA, rhoA, rhoI, ...) that `rotbeam_env.fem` builds the element from.
Imports nothing else of the package.
"""
