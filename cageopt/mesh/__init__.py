"""Objects given as meshes, caged through a primitive they contain (paper, Sec. IV.E).

* :mod:`.load` — reading a watertight mesh (trimesh) into a :class:`MeshObject`,
  and the synthetic test meshes (:func:`mug`, ...);
* :mod:`.primitives` — fitting a sphere, disk or ring that the mesh provably
  contains;
* :mod:`.composite` — the composite certificate (primitive caged, contained,
  whole mesh collision-free) and synthesis through the primitive.

trimesh is imported only by mesh problems (``cageopt.problem`` loads it lazily).
"""
