"""Mesh objects caged through a primitive they contain (paper, Sec. IV.E); the
objects themselves are :mod:`cageopt.mesh_objects`'.

* :mod:`.primitives` — fitting a sphere, disk or ring that the mesh provably
  contains;
* :mod:`.composite` — the composite certificate (primitive caged, contained,
  whole mesh collision-free) and synthesis through the primitive;
* :mod:`.inner_spheres` — balls proven inside the solid, covering it (what a
  cell prover's "every pose collides" test uses), and exact surface distances.
"""
