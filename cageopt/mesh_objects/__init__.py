"""Objects given as meshes (paper, Sec. IV.E), as the model sees them:
:mod:`.load` reads a watertight mesh (trimesh) into a :class:`MeshObject`, and
makes the synthetic test meshes (:func:`~.load.mug`, …). How a mesh is caged
is :mod:`cageopt.mesh`'s (the primitive fits and the composite certificate).

trimesh is imported only by mesh problems (``cageopt.problem`` loads this
package lazily).
"""
