"""The model library, built from code (no downloads).

- ``objects``: the 16 categories' instances plus the 8 single-object experiment objects, each
  in the canonical object frame of ``../shared/labels/README.md``
  (:func:`worlds.library.objects.all_objects`, :func:`worlds.library.objects.get_object`).
- ``external``: an OBJ/STL/URDF file turned into one more object
  (:func:`worlds.library.external.object_from_file`).
- ``areas``: the placing areas (maintained separately).
"""
