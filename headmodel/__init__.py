"""headmodel: the personalized model itself, and the generic head it is made from.

    scenegraph     Scene, Transform, Shape, IndexedFaceSet: the VRML 97 scene graph in memory
    formats/       one module per file format behind a registry (VRML 97, OBJ, PLY, STL, OFF, .fap)
    adt            Animation Definition Tables: data model (adt_tables), text format, validation
    fdt            the same tables as MPEG-4 FaceDefTables / FaceDefMesh / FaceDefTransform
    adt_eval       evaluation of an ADT at FAP values (compile_adt), fap_values: the values
    temporal       the temporal animation parameters (onset, climax, offset; blinks, nods)
    faps           the FAP table; feature_points: the MPEG-4 feature points and FAPUs
    generic        the generic head (load_generic_head, generic_dir); resources: package data
    generic_build/ the generic head's builder from the vendored MakeHuman assets
    makehuman/     the MakeHuman face model: identity sliders and expression units
    geometry, surface_distance, surface_correspondence, grid, camera   arrays in, arrays out
    image_sampling bilinear samples of an image at pixel or texture positions
    render         pictures of a scene (numpy rasterizer or open3d), contact sheets
    atomic, errors write-then-rename outputs; InputError (path and line)

headmodel imports none of the other packages.  Add a file format as one module in formats/ and
one ``register_format`` line in formats/__init__.py.
"""

__all__ = ["scenegraph", "formats", "adt", "adt_tables", "fdt", "adt_eval", "fap_values", "temporal", "faps",
           "feature_points", "generic", "resources", "generic_build", "makehuman", "geometry",
           "surface_distance", "surface_correspondence", "grid", "camera", "image_sampling", "render", "scene_parts",
           "options", "atomic", "errors"]
