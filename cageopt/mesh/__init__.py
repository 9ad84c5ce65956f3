"""Objects given as meshes, caged through a primitive they contain (paper, Sec. IV.E).

* :mod:`.load` — reading a watertight mesh (trimesh) into a :class:`MeshObject`,
  and the synthetic test meshes (:func:`mug`, ...);
* :mod:`.primitives` — fitting a sphere, disk or ring that the mesh provably
  contains;
* :mod:`.composite` — the composite certificate (primitive caged, contained,
  whole mesh collision-free) and synthesis through the primitive;
* :mod:`.inner_spheres` — balls proven inside the solid, covering it (what a
  cell prover's "every pose collides" test uses), and exact surface distances.

trimesh is imported only by mesh problems (``cageopt.problem`` loads it lazily).
"""
