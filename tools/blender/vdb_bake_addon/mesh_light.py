"""The baked light written onto the scene's meshes as a colour attribute, and material variants
that show it (docs/USER_GUIDE.md, "Baked light on Blender meshes (colour attributes)").

No lighting rule lives here: the light of each corner, and where a mesh is split so its corners
hold the light, come from the vdb_bake Python module (``Cache.light_mesh``, which
src/vdb_bake/export/mesh_light.h explains). This file only moves Blender's data in and out:

  * each mesh object's evaluated mesh (modifiers, shape keys applied) is triangulated, taken to
    world space and on to the add-on's scene space (Blender Z-up metres as vdb_bake Y-up:
    scene_writer._yup), and handed to ``light_mesh``;
  * the refined triangles come back with, per corner, the input triangle they lie in and their
    barycentric weights there: a new mesh datablock is built from them in the object's local
    space, its face-corner attributes (UV maps, colour attributes, ...) and point attributes
    interpolated through those weights, its face attributes (material index, smooth/flat) taken
    from the parent's polygon; the light is the FLOAT_COLOR corner attribute LIGHT_ATTRIBUTE;
  * the object gets the new mesh; the original mesh is kept (fake user) and named in the
    object's custom property ORIGINAL_MESH, the modifiers whose result the new mesh already
    holds are turned off (ORIGINAL_MODIFIERS), and restore() puts all of it back.

Every change to bpy.data happens in apply(), after all meshes were lit: a failure before it
(the module, the file, the scene check) leaves the scene as it was.
"""
import bpy
import numpy as np
from mathutils import Matrix

LIGHT_ATTRIBUTE = "vdb_bake_light"
VARIANT_SUFFIX = " (vdb_bake)"
# Custom properties of an object carrying the baked light (restore() reads them).
ORIGINAL_MESH = "vdb_bake_original_mesh"
ORIGINAL_MATERIALS = "vdb_bake_original_materials"  # object-linked slots' materials, by slot
ORIGINAL_MODIFIERS = "vdb_bake_original_modifiers"  # "name|viewport|render" of those turned off

# Blender Z-up (x, y, z) -> vdb_bake's Y-up scene space (x, z, -y), scene_writer._yup's rotation.
_YUP = Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, -1, 0, 0), (0, 0, 0, 1)))
# Attribute value layouts foreach_get/foreach_set read, by data type: (field, components).
_FLOAT_TYPES = {"FLOAT": ("value", 1), "FLOAT2": ("vector", 2), "FLOAT_VECTOR": ("vector", 3),
                "FLOAT_COLOR": ("color", 4), "BYTE_COLOR": ("color", 4)}
_COPY_TYPES = {"FLOAT": ("value", 1, np.float32), "INT": ("value", 1, np.int32),
               "BOOLEAN": ("value", 1, bool), "FLOAT2": ("vector", 2, np.float32),
               "FLOAT_VECTOR": ("vector", 3, np.float32), "FLOAT_COLOR": ("color", 4, np.float32),
               "BYTE_COLOR": ("color", 4, np.float32), "INT8": ("value", 1, np.int32),
               "INT32_2D": ("value", 2, np.int32)}


class MeshLightError(Exception):
    """One line, for the operator's report."""


def _matrix(m):
    return np.array([list(r) for r in m], dtype=np.float64)


def lit_objects(context):
    """The mesh objects a render of the scene includes (scene_writer's rule), in scene order."""
    from .scene_writer import _rendered_collections
    rendered = _rendered_collections(context.view_layer)
    return [ob for ob in context.scene.objects if ob.type == "MESH" and not ob.hide_render
            and any(c.name in rendered for c in ob.users_collection)]


def _attribute_array(attr, n, field, width, dtype=np.float32):
    a = np.empty(n * width, dtype=dtype)
    attr.data.foreach_get(field, a)
    return a.reshape(n, width)


class _Source:
    """One object's evaluated mesh, triangulated, as light_mesh takes it, and what its new mesh
    copies from it."""

    def __init__(self, ob, depsgraph):
        self.ob = ob
        ev = ob.evaluated_get(depsgraph)
        me = ev.to_mesh(preserve_all_data_layers=True, depsgraph=depsgraph)
        try:
            me.calc_loop_triangles()
            nt, nv = len(me.loop_triangles), len(me.vertices)
            self.vertex_tri = np.empty(nt * 3, np.int32)
            me.loop_triangles.foreach_get("vertices", self.vertex_tri)
            self.loop_tri = np.empty(nt * 3, np.int32)
            me.loop_triangles.foreach_get("loops", self.loop_tri)
            self.polygon = np.empty(nt, np.int32)
            me.loop_triangles.foreach_get("polygon_index", self.polygon)
            self.vertex_tri, self.loop_tri = self.vertex_tri.reshape(nt, 3), self.loop_tri.reshape(nt, 3)
            co = np.empty(nv * 3, np.float32)
            me.vertices.foreach_get("co", co)
            self.local = co.reshape(nv, 3).astype(np.float64)
            self.matrix = _matrix(ev.matrix_world)
            # A mirrored object's triangles are wound the other way in world space: flipped for
            # light_mesh (counter-clockwise front, as scene_writer writes them), flipped back after.
            self.flip = np.linalg.det(self.matrix[:3, :3]) < 0.0
            self.singular = abs(np.linalg.det(self.matrix[:3, :3])) < 1e-30
            self.corner_attrs, self.point_attrs, self.face_attrs = [], [], []
            for a in me.attributes:
                if a.name.startswith(".") or a.name == "position" or a.name == LIGHT_ATTRIBUTE:
                    continue  # Blender's internal layers; the light is written anew
                if a.domain == "CORNER" and a.data_type in _FLOAT_TYPES:
                    field, w = _FLOAT_TYPES[a.data_type]
                    self.corner_attrs.append((a.name, a.data_type, _attribute_array(a, len(me.loops), field, w)))
                elif a.domain == "POINT" and a.data_type in _FLOAT_TYPES:
                    field, w = _FLOAT_TYPES[a.data_type]
                    self.point_attrs.append((a.name, a.data_type, _attribute_array(a, nv, field, w)))
                elif a.domain == "FACE" and a.data_type in _COPY_TYPES:
                    field, w, dt = _COPY_TYPES[a.data_type]
                    self.face_attrs.append((a.name, a.data_type, _attribute_array(a, len(me.polygons), field, w, dt)))
            self.uv_names = [uv.name for uv in me.uv_layers]
            self.uv_active = me.uv_layers.active.name if me.uv_layers.active else None
            self.uv_render = next((uv.name for uv in me.uv_layers if uv.active_render), None)
            mi = np.zeros(len(me.polygons), np.int32)
            me.polygons.foreach_get("material_index", mi)
            self.material_index = mi
        finally:
            ev.to_mesh_clear()
        if self.flip:
            self.vertex_tri, self.loop_tri = self.vertex_tri[:, [0, 2, 1]], self.loop_tri[:, [0, 2, 1]]

    def scene_vertices(self):
        """The vertices in the add-on's scene space (world, Y-up metres), float32 (V, 3)."""
        m = _matrix(_YUP) @ self.matrix
        return (self.local @ m[:3, :3].T + m[:3, 3]).astype(np.float32)

    def to_local(self, v):
        """Scene-space points (float, (N, 3)) back in the object's local space."""
        inv = np.linalg.inv(_matrix(_YUP) @ self.matrix)
        return v.astype(np.float64) @ inv[:3, :3].T + inv[:3, 3]


def light(module, cache, context, tolerance=None, max_triangles=None, refine=True, threads=0,
          progress=None):
    """The lit meshes, [(object, source, light_mesh's dict)], computed without changing bpy.data.
    tolerance / max_triangles None: the module's defaults."""
    depsgraph = context.evaluated_depsgraph_get()
    out = []
    objects = lit_objects(context)
    for i, ob in enumerate(objects):
        src = _Source(ob, depsgraph)
        if len(src.vertex_tri) == 0:
            continue
        if src.singular:
            raise MeshLightError(f"object '{ob.name}': its transform has no inverse (a scale of 0); "
                                 "its light cannot be put back into its own space")
        if progress:
            progress(ob, i, len(objects))
        try:
            lit = cache.light_mesh(np.ascontiguousarray(src.scene_vertices()),
                                   np.ascontiguousarray(src.vertex_tri, dtype=np.uint32),
                                   tolerance=tolerance, max_triangles=max_triangles, refine=refine,
                                   threads=threads)
        except module.Error as e:
            raise MeshLightError(f"object '{ob.name}': vdb_bake: {str(e).splitlines()[0]}") from None
        out.append((ob, src, lit))
    return out


def _build_mesh(src, lit, name, materials):
    tris = np.asarray(lit["triangles"], np.int64)
    parent = np.asarray(lit["parent"], np.int64)
    bary = np.asarray(lit["barycentric"], np.float64)  # (T', 3 corners, 3 weights)
    colour = np.asarray(lit["light"], np.float32)
    if src.flip:  # back to the object's own winding
        tris, bary, colour = tris[:, [0, 2, 1]], bary[:, [0, 2, 1]], colour[:, [0, 2, 1]]
    nt, nv = len(tris), len(lit["vertices"])
    me = bpy.data.meshes.new(name)
    me.vertices.add(nv)
    me.loops.add(3 * nt)
    me.polygons.add(nt)
    me.vertices.foreach_set("co", src.to_local(np.asarray(lit["vertices"])).astype(np.float32).ravel())
    me.loops.foreach_set("vertex_index", tris.astype(np.int32).ravel())
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * nt, 3, dtype=np.int32))
    poly = src.polygon[parent]  # each output triangle's polygon of the evaluated mesh
    me.update(calc_edges=True)
    for m in materials:
        me.materials.append(m)
    me.polygons.foreach_set("material_index", src.material_index[poly].astype(np.int32))

    def corner_values(per_loop):  # (loops, w) -> (3 T', w): each output corner's interpolation
        parent_loops = src.loop_tri[parent]  # (T', 3)
        vals = per_loop[parent_loops]  # (T', 3 parent corners, w)
        return np.einsum("tck,tkw->tcw", bary, vals).reshape(3 * nt, -1)

    for uv_name in src.uv_names:
        me.uv_layers.new(name=uv_name, do_init=False)
    for aname, dtype, values in src.corner_attrs:
        field, w = _FLOAT_TYPES[dtype]
        attr = me.attributes.get(aname) or me.attributes.new(aname, dtype, "CORNER")
        attr.data.foreach_set(field, corner_values(values.astype(np.float64)).astype(np.float32).ravel())
    if src.uv_active and src.uv_active in me.uv_layers:
        me.uv_layers.active = me.uv_layers[src.uv_active]
    if src.uv_render and src.uv_render in me.uv_layers:
        me.uv_layers[src.uv_render].active_render = True
    corner_vertex = tris.ravel()
    for aname, dtype, values in src.point_attrs:
        field, w = _FLOAT_TYPES[dtype]
        parent_verts = src.vertex_tri[parent]
        per_corner = np.einsum("tck,tkw->tcw", bary, values.astype(np.float64)[parent_verts]).reshape(3 * nt, -1)
        out = np.zeros((nv, w), np.float64)
        out[corner_vertex] = per_corner  # a shared vertex's corners agree: any one of them
        attr = me.attributes.new(aname, dtype, "POINT")
        attr.data.foreach_set(field, out.astype(np.float32).ravel())
    for aname, dtype, values in src.face_attrs:
        if aname == "material_index":
            continue
        field, w, dt = _COPY_TYPES[dtype]
        attr = me.attributes.get(aname) or me.attributes.new(aname, dtype, "FACE")
        attr.data.foreach_set(field, values[poly].ravel())
    ca = me.color_attributes.new(LIGHT_ATTRIBUTE, "FLOAT_COLOR", "CORNER")
    rgba = np.ones((3 * nt, 4), np.float32)
    rgba[:, :3] = colour.reshape(3 * nt, 3)
    ca.data.foreach_set("color", rgba.ravel())
    me.color_attributes.active_color = ca
    me.color_attributes.render_color_index = me.color_attributes.find(LIGHT_ATTRIBUTE)
    me.validate(clean_customdata=False)
    return me


# --- material variants -----------------------------------------------------------------------
def _source_of(tree, socket):
    """(output socket linked into @socket or None, its value)."""
    if socket.is_linked:
        return socket.links[0].from_socket, socket.default_value
    return None, socket.default_value


def _output_surface(mat):
    if not (mat.use_nodes and mat.node_tree):
        return None, None
    out = next((n for n in mat.node_tree.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
    surf = out.inputs["Surface"] if out else None
    return out, (surf.links[0].from_node if surf is not None and surf.is_linked else None)


def make_variant(mat, renamed):
    """The variant of @mat (None: Blender's default grey): a copy whose surface is Emission of
    (LIGHT_ATTRIBUTE x its diffuse albedo) + its own emission, strength 1. The albedo is the
    Principled BSDF's Base Color (its value, or whatever node feeds it: an image texture is
    evaluated as in the original) times (1 - Metallic)(1 - Transmission Weight) by their values;
    a Diffuse BSDF's Color; an Emission alone reflects nothing; any other set-up its viewport
    colour (scene_writer's reading of the same material)."""
    name = (mat.name if mat else "Material") + VARIANT_SUFFIX
    old = bpy.data.materials.get(name)
    if old is not None:  # a variant of an earlier run (or the user's): this one takes the name
        renamed.append((old, name))
        old.name = name + " (previous)"
    var = mat.copy() if mat else bpy.data.materials.new(name)
    var.name = name
    var["vdb_bake_variant_of"] = mat.name if mat else ""
    var.use_nodes = True
    tree = var.node_tree
    nodes, links = tree.nodes, tree.links
    out, surface = _output_surface(var)
    if out is None:
        out = nodes.new("ShaderNodeOutputMaterial")
        out.is_active_output = True
    albedo_socket, albedo, factor = None, (0.8, 0.8, 0.8, 1.0), 1.0
    emit_socket, emit, strength_socket, strength = None, (0.0, 0.0, 0.0, 1.0), None, 0.0
    if surface is not None and surface.type == "BSDF_PRINCIPLED":
        p = surface.inputs
        albedo_socket, albedo = _source_of(tree, p["Base Color"])
        factor = (1.0 - float(p["Metallic"].default_value)) * (1.0 - float(p["Transmission Weight"].default_value))
        emit_socket, emit = _source_of(tree, p["Emission Color"])
        strength_socket, strength = _source_of(tree, p["Emission Strength"])
    elif surface is not None and surface.type == "BSDF_DIFFUSE":
        albedo_socket, albedo = _source_of(tree, surface.inputs["Color"])
    elif surface is not None and surface.type == "EMISSION":
        albedo, factor = (0.0, 0.0, 0.0, 1.0), 0.0
        emit_socket, emit = _source_of(tree, surface.inputs["Color"])
        strength_socket, strength = _source_of(tree, surface.inputs["Strength"])
    elif mat is not None:
        albedo = tuple(mat.diffuse_color)
    x = out.location.x
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_type = "GEOMETRY"
    attr.attribute_name = LIGHT_ATTRIBUTE
    attr.location = (x - 600, out.location.y - 300)
    mul = nodes.new("ShaderNodeVectorMath")
    mul.operation = "MULTIPLY"
    mul.label = "light x albedo"
    mul.location = (x - 400, out.location.y - 300)
    links.new(attr.outputs["Color"], mul.inputs[0])
    if albedo_socket is not None:
        links.new(albedo_socket, mul.inputs[1])
    else:
        mul.inputs[1].default_value = tuple(albedo[:3])
    scaled = nodes.new("ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    scaled.label = "diffuse factor"
    scaled.location = (x - 250, out.location.y - 300)
    links.new(mul.outputs["Vector"], scaled.inputs[0])
    scaled.inputs["Scale"].default_value = factor
    colour = scaled.outputs["Vector"]
    if emit_socket is not None or strength_socket is not None or (strength > 0 and any(c > 0 for c in emit[:3])):
        own = nodes.new("ShaderNodeVectorMath")
        own.operation = "SCALE"
        own.label = "own emission"
        own.location = (x - 250, out.location.y - 450)
        if emit_socket is not None:
            links.new(emit_socket, own.inputs[0])
        else:
            own.inputs[0].default_value = tuple(emit[:3])
        if strength_socket is not None:
            links.new(strength_socket, own.inputs["Scale"])
        else:
            own.inputs["Scale"].default_value = float(strength)
        add = nodes.new("ShaderNodeVectorMath")
        add.operation = "ADD"
        add.location = (x - 120, out.location.y - 380)
        links.new(colour, add.inputs[0])
        links.new(own.outputs["Vector"], add.inputs[1])
        colour = add.outputs["Vector"]
    em = nodes.new("ShaderNodeEmission")
    em.location = (x - 0, out.location.y - 300)
    em.inputs["Strength"].default_value = 1.0
    links.new(colour, em.inputs["Color"])
    links.new(em.outputs["Emission"], out.inputs["Surface"])
    for sock in ("Volume", "Displacement"):
        for link in list(out.inputs[sock].links):
            links.remove(link)
    return var


# --- applying and restoring ------------------------------------------------------------------
def restore(ob):
    """Puts @ob's original mesh, materials and modifiers back; True when it carried the light.
    The baked mesh is left to Blender (removed when nothing uses it)."""
    name = ob.get(ORIGINAL_MESH)
    if name is None:
        return False
    original = bpy.data.meshes.get(name)
    if original is not None:
        ob.data = original
        original.use_fake_user = False  # used by the object again
    for i, mname in enumerate(ob.get(ORIGINAL_MATERIALS, [])):
        if i < len(ob.material_slots) and ob.material_slots[i].link == "OBJECT":
            ob.material_slots[i].material = bpy.data.materials.get(mname) if mname else None
    for entry in ob.get(ORIGINAL_MODIFIERS, []):
        mod_name, viewport, render = entry.rsplit("|", 2)
        mod = ob.modifiers.get(mod_name)
        if mod is not None:
            mod.show_viewport, mod.show_render = viewport == "1", render == "1"
    for key in (ORIGINAL_MESH, ORIGINAL_MATERIALS, ORIGINAL_MODIFIERS):
        if key in ob:
            del ob[key]
    return True


def snapshot(ob):
    """What restore() changes, to put back when a later step fails."""
    keys = {k: (list(ob[k]) if k != ORIGINAL_MESH else ob[k]) for k in
            (ORIGINAL_MESH, ORIGINAL_MATERIALS, ORIGINAL_MODIFIERS) if k in ob}
    return (ob, ob.data, [s.material for s in ob.material_slots],
            [(m.name, m.show_viewport, m.show_render) for m in ob.modifiers], keys)


def put_back(state):
    ob, data, mats, mods, keys = state
    ob.data = data
    for s, m in zip(ob.material_slots, mats):
        if s.link == "OBJECT":
            s.material = m
    for name, viewport, render in mods:
        mod = ob.modifiers.get(name)
        if mod is not None:
            mod.show_viewport, mod.show_render = viewport, render
    for k, v in keys.items():
        ob[k] = v
    original = bpy.data.meshes.get(keys.get(ORIGINAL_MESH, ""))
    if original is not None:
        original.use_fake_user = True


def apply(lit_meshes, assign_variants=True):
    """Gives each object of @lit_meshes (light()'s result) its new mesh and, with
    @assign_variants, the variant materials. Returns (objects, triangles, variants, renamed):
    renamed, the (block, name) of earlier variants that gave their name to the new ones."""
    variants = {}
    created = []
    renamed = []
    try:
        plans = []
        for ob, src, lit in lit_meshes:
            original = ob.data
            mats = list(original.materials)
            slot_mats = [s.material for s in ob.material_slots]
            for m in slot_mats or [None]:
                key = m.name if m else ""
                if key not in variants:
                    variants[key] = make_variant(m, renamed)
                    created.append(variants[key])
            data_mats = [variants[m.name if m else ""] if assign_variants else m for m in mats]
            if not mats and assign_variants:  # no slots: Blender's default grey, as a variant
                data_mats = [variants[""]]
            me = _build_mesh(src, lit, ob.name + VARIANT_SUFFIX, data_mats)
            created.append(me)
            plans.append((ob, original, me, slot_mats))
    except BaseException:
        for block in created:  # nothing of a failed run stays behind
            coll = bpy.data.meshes if isinstance(block, bpy.types.Mesh) else bpy.data.materials
            coll.remove(block)
        for block, name in reversed(renamed):
            block.name = name
        raise
    tris = 0
    for ob, original, me, slot_mats in plans:
        original.use_fake_user = True
        ob[ORIGINAL_MESH] = original.name
        ob[ORIGINAL_MATERIALS] = [m.name if (m and s.link == "OBJECT") else ""
                                  for s, m in zip(ob.material_slots, slot_mats)]
        ob.data = me
        if assign_variants:
            for s, m in zip(ob.material_slots, slot_mats):
                if s.link == "OBJECT":
                    s.material = variants[m.name if m else ""]
        turned_off = []
        for mod in ob.modifiers:  # the new mesh holds their result already
            if mod.show_viewport or mod.show_render:
                turned_off.append(f"{mod.name}|{int(mod.show_viewport)}|{int(mod.show_render)}")
                mod.show_viewport = mod.show_render = False
        ob[ORIGINAL_MODIFIERS] = turned_off
        tris += len(me.polygons)
    return [p[0] for p in plans], tris, list(variants.values()), renamed


def bake_onto_meshes(context, load_cache, module, tolerance=None, max_triangles=None, refine=True,
                     assign_variants=True, threads=0, progress=None):
    """The whole operation, all or nothing: the objects carrying an earlier run's light get
    their originals back first (the scene the bake is checked against is the one it was baked
    from), then @load_cache() gives the bake (checked against that scene), every mesh is lit,
    and only then are the new meshes and materials made and assigned. Any failure puts the
    earlier state back and re-raises. Returns (objects, triangles, variants)."""
    states = [snapshot(ob) for ob in context.scene.objects if ORIGINAL_MESH in ob]
    for state in states:
        restore(state[0])
    # The earlier run's meshes give their names to the new ones (put back on failure).
    earlier = [(data, data.name) for data in {state[1] for state in states}]
    for data, name in earlier:
        data.name = name + " (previous)"
    try:
        cache = load_cache()
        lit = light(module, cache, context, tolerance, max_triangles, refine, threads, progress)
        if not lit:
            raise MeshLightError("the scene has no mesh object a render includes")
        objects, tris, variants, renamed = apply(lit, assign_variants)
    except BaseException:
        for data, name in earlier:
            data.name = name
        for state in states:
            put_back(state)
        raise
    # The earlier run's meshes and variants are used by nothing now.
    for data, _ in earlier:
        if data.users == 0:
            bpy.data.meshes.remove(data)
    for block, _ in renamed:
        if block.users == 0:
            bpy.data.materials.remove(block)
    return objects, tris, variants
