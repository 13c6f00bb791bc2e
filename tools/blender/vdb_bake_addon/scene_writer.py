"""The open Blender scene as a vdb_bake scene file, read from Blender itself (no glTF export).

write_scene(context, json_path) writes `json_path` (docs/SCENE_FORMAT.md) and, in the folder
`<json stem>/` beside it, one OBJ per material (the evaluated meshes: modifiers applied, world
coordinates in metres, Blender's winding; every position and direction in the Y-up space of
Blender's glTF exporter, _yup) and the image textures that are not
files on disk. It returns the warnings: one line per material, object, light or world setting
that does not translate, naming it and saying what was done instead. Nothing is dropped silently.

What translates (Cycles' conventions; docs/USER_GUIDE.md, "What the add-on reads"), of the
objects a render includes (not Disable in Renders, in a collection the view layer renders;
hidden in the viewport or not):
  * Principled BSDF materials: Base Color (a value or an Image Texture node), Metallic and
    Roughness (values or Image Texture nodes, packed as a metallic-roughness map), IOR, Specular IOR Level, Transmission Weight, Emission Color x Emission Strength
    (a value or an Image Texture node); an Emission or a Diffuse BSDF node alone. Any other node
    set-up is read as its viewport colour.
  * Lights: point and spot (power in W, colour, Radius, Soft Falloff; a spot's Size and Blend),
    sun (Strength in W/m^2, Angle), area (square, rectangle, disk, ellipse; size times the
    object's scale, power in W).
  * The world's Background colour x strength as a constant sky.
  * The scene camera (perspective; sensor fit auto, horizontal or vertical) as the first camera.
"""
import json
import math
import os
import re
import shutil
import warnings

import bpy

# Object types Blender evaluates to a mesh (modifiers, curves' bevels, text).
_MESH_TYPES = {"MESH", "CURVE", "SURFACE", "FONT", "META"}
# Principled BSDF inputs other than those read whose non-default value changes the look.
_IGNORED_INPUTS = [("Coat Weight", 0.0), ("Sheen Weight", 0.0), ("Subsurface Weight", 0.0),
                   ("Anisotropic", 0.0), ("Alpha", 1.0), ("Thin Film Thickness", 0.0)]


def _vec(v):
    return [float(x) for x in v]


def uses_nodes(idblock):
    """True when Blender shades @p idblock (a material, world or light) by its node tree. In 4.5
    that is its Use Nodes switch; from 5.0 on every one has a tree that is always used, and
    use_nodes, still there, is deprecated (always true; reading it warns)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return bool(getattr(idblock, "use_nodes", True)) and idblock.node_tree is not None


def _default_light_tree(tree):
    """True when a light's node tree changes nothing: the Emission node Blender makes (white,
    strength 1, nothing linked into it) into the active Light Output. Blender 5 gives every
    light that tree; a colour or strength set in it, or any other node feeding the output,
    would scale or shape the light, which the scene file cannot say."""
    out = next((n for n in tree.nodes if n.type == "OUTPUT_LIGHT" and n.is_active_output), None)
    surf = out.inputs["Surface"] if out else None
    if surf is None or not surf.is_linked:
        return False
    node = surf.links[0].from_node
    if node.type != "EMISSION":
        return False
    colour, strength = node.inputs["Color"], node.inputs["Strength"]
    return (not colour.is_linked and not strength.is_linked
            and all(abs(c - 1.0) < 1e-6 for c in colour.default_value[:3])
            and abs(strength.default_value - 1.0) < 1e-6)


def _yup(v):
    """Blender's Z-up (x, y, z) as vdb_bake's Y-up scene space (x, z, -y): the conversion of
    Blender's glTF exporter, which the add-on's volume import undoes (volume_import.py)."""
    return [float(v[0]), float(v[2]), -float(v[1])]


def _safe(name):
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "unnamed"


def _rendered_collections(view_layer):
    """Names of the collections whose objects a render of @p view_layer includes: not excluded
    from the view layer, not disabled in renders, nor inside one that is."""
    out = set()

    def walk(lc, off):
        off = off or lc.exclude or lc.collection.hide_render
        if not off:
            out.add(lc.collection.name)
        for child in lc.children:
            walk(child, off)
    walk(view_layer.layer_collection, False)
    return out


class _Writer:
    def __init__(self, context, json_path):
        self.context = context
        self.scene = context.scene
        self.rendered = _rendered_collections(context.view_layer)
        self.json_path = os.path.abspath(json_path)
        self.folder = os.path.splitext(self.json_path)[0]
        self.rel_folder = os.path.basename(self.folder)
        self.warnings = []
        self.textures = {}  # image name -> path relative to the JSON file

    def warn(self, what):
        self.warnings.append(what)

    def renders(self, ob):
        """What a Cycles render (F12) includes: not Disable in Renders, in a rendered collection
        (hidden in the viewport or not, as Cycles renders it)."""
        return not ob.hide_render and any(c.name in self.rendered for c in ob.users_collection)

    # --- textures -------------------------------------------------------------------------------
    def texture(self, image, where):
        """The image as a path relative to the JSON file (a file on disk as it is, else saved as
        a PNG in the scene folder), or None with a warning."""
        if image.name in self.textures:
            return self.textures[image.name]
        path = None
        src = bpy.path.abspath(image.filepath, library=image.library) if image.filepath else ""
        if image.source == "FILE" and not image.packed_file and src and os.path.isfile(src):
            dst = os.path.join(self.folder, _safe(image.name) + os.path.splitext(src)[1])
            shutil.copyfile(src, dst)
            path = os.path.join(self.rel_folder, os.path.basename(dst))
        else:
            dst = os.path.join(self.folder, _safe(image.name) + ".png")
            try:
                copy = image.copy()
                copy.filepath_raw = dst
                copy.file_format = "PNG"
                copy.save()
                bpy.data.images.remove(copy)
                path = os.path.join(self.rel_folder, os.path.basename(dst))
            except RuntimeError as e:
                self.warn(f"{where}: image '{image.name}' could not be written ({e}); its texture "
                          "is left out")
        self.textures[image.name] = path
        return path

    def metallic_roughness(self, mat, rough, metal, where):
        """Roughness image @p rough and metallic image @p metal (either may be None: a channel of
        1) as one PNG, G = roughness, B = metallic, at the larger one's size; its path relative to
        the JSON file, or None with a warning."""
        import numpy as np

        def channel(image, size):
            if image is None:
                return np.ones(size[0] * size[1], dtype=np.float32)
            img = image
            if tuple(image.size) != tuple(size):
                img = image.copy()
                img.scale(size[0], size[1])
            px = np.empty(size[0] * size[1] * 4, dtype=np.float32)
            img.pixels.foreach_get(px)
            if img is not image:
                bpy.data.images.remove(img)
            v = px[0::4].copy()  # the red channel: a greyscale map's value
            if image.colorspace_settings.name == "sRGB" and not image.is_float:
                v = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)  # as Cycles decodes it
            return v
        sizes = [tuple(i.size) for i in (rough, metal) if i is not None]
        size = max(sizes, key=lambda wh: wh[0] * wh[1])
        if size[0] == 0 or size[1] == 0:
            self.warn(f"{where}: its roughness or metallic image has no pixels; the values are used")
            return None
        try:
            g, b = channel(rough, size), channel(metal, size)
            out = np.ones(size[0] * size[1] * 4, dtype=np.float32)
            out[0::4], out[1::4], out[2::4] = 0.0, g, b
            img = bpy.data.images.new(f"{mat.name}_metallic_roughness", size[0], size[1], alpha=False)
            img.colorspace_settings.name = "Non-Color"
            img.pixels.foreach_set(out)
            dst = os.path.join(self.folder, _safe(mat.name) + "_metallic_roughness.png")
            img.filepath_raw = dst
            img.file_format = "PNG"
            img.save()
            bpy.data.images.remove(img)
        except RuntimeError as e:
            self.warn(f"{where}: its roughness/metallic maps could not be packed ({e}); the values are used")
            return None
        return os.path.join(self.rel_folder, os.path.basename(dst))

    # --- materials ------------------------------------------------------------------------------
    def _image_of(self, socket, where, what):
        """An Image Texture node linked straight into @p socket, else None (a warning for any
        other link)."""
        if not socket.is_linked:
            return None
        node = socket.links[0].from_node
        if node.type == "TEX_IMAGE" and node.image is not None:
            if node.inputs["Vector"].is_linked:
                self.warn(f"{where}: the texture coordinates of its {what} image are linked (a "
                          "mapping); the mesh's UV map is used as it is")
            return node.image
        self.warn(f"{where}: its {what} comes from a '{node.bl_idname}' node; only an Image "
                  "Texture node (or a value) translates, its value is used")
        return None

    def material(self, mat):
        """The JSON material override of Blender material @p mat (None: Blender's default)."""
        if mat is None:
            return {"albedo": [0.8, 0.8, 0.8], "roughness": 0.5, "specular": 0.5, "ior": 1.5}
        where = f"material '{mat.name}'"
        principled = None
        if uses_nodes(mat):
            out = next((n for n in mat.node_tree.nodes
                        if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
            surf = out.inputs["Surface"] if out else None
            node = surf.links[0].from_node if surf is not None and surf.is_linked else None
            if out is not None and out.inputs["Volume"].is_linked:
                self.warn(f"{where}: its volume shader does not translate (vdb_bake bakes surfaces)")
            if node is not None and node.type == "BSDF_PRINCIPLED":
                principled = node
            elif node is not None and node.type == "EMISSION":
                # An emitter that reflects nothing (Cycles lights both faces; vdb_bake the front).
                for name in ("Color", "Strength"):
                    if node.inputs[name].is_linked:
                        self.warn(f"{where}: its Emission {name} is linked; its value is used")
                s = float(node.inputs["Strength"].default_value)
                return {"albedo": [0.0, 0.0, 0.0], "roughness": 1.0, "specular": 0.0,
                        "emission": [c * s for c in _vec(node.inputs["Color"].default_value[:3])]}
            elif node is not None and node.type == "BSDF_DIFFUSE":
                if node.inputs["Color"].is_linked:
                    self.warn(f"{where}: its Diffuse Color is linked; its value is used")
                return {"albedo": _vec(node.inputs["Color"].default_value[:3]), "roughness": 1.0,
                        "specular": 0.0}
        if principled is None:
            self.warn(f"{where}: not a Principled BSDF into the material output; its viewport "
                      "colour is used as a Lambert albedo")
            return {"albedo": _vec(mat.diffuse_color[:3]), "roughness": 1.0, "specular": 0.0}
        p = principled.inputs
        m = {"albedo": _vec(p["Base Color"].default_value[:3]),
             "metallic": float(p["Metallic"].default_value),
             "roughness": float(p["Roughness"].default_value),
             "specular": min(1.0, float(p["Specular IOR Level"].default_value)),
             "transmission": float(p["Transmission Weight"].default_value),
             "ior": max(1.0, float(p["IOR"].default_value))}
        if float(p["Specular IOR Level"].default_value) > 1.0:
            self.warn(f"{where}: Specular IOR Level above 1 is read as 1")
        base = self._image_of(p["Base Color"], where, "Base Color")
        if base is not None:
            m["albedo"] = [1.0, 1.0, 1.0]
            tex = self.texture(base, where)
            if tex:
                m["albedo_texture"] = tex
        # Roughness and metallic maps: packed as glTF's metallic-roughness map (G roughness,
        # B metallic, linear), which the scene format reads; the factors then are 1 for a map,
        # the value for a constant (its channel 1).
        rough = self._image_of(p["Roughness"], where, "Roughness") if p["Roughness"].is_linked else None
        metal = self._image_of(p["Metallic"], where, "Metallic") if p["Metallic"].is_linked else None
        if rough is not None or metal is not None:
            tex = self.metallic_roughness(mat, rough, metal, where)
            if tex:
                m["metallic_roughness_texture"] = tex
                if rough is not None:
                    m["roughness"] = 1.0
                if metal is not None:
                    m["metallic"] = 1.0
        for name in ("IOR", "Specular IOR Level", "Transmission Weight"):
            if p[name].is_linked:
                self.warn(f"{where}: its {name} input is linked; its value "
                          f"{p[name].default_value:.3g} is used")
        strength = float(p["Emission Strength"].default_value)
        colour = _vec(p["Emission Color"].default_value[:3])
        emission_image = self._image_of(p["Emission Color"], where, "Emission Color")
        if strength > 0.0 and (emission_image is not None or any(c > 0.0 for c in colour)):
            if emission_image is not None:
                tex = self.texture(emission_image, where)
                if tex:
                    m["emission_texture"] = tex
                m["emission"] = [strength] * 3
            else:
                m["emission"] = [c * strength for c in colour]
        if p["Emission Strength"].is_linked:
            self.warn(f"{where}: its Emission Strength input is linked; its value {strength:.3g} is used")
        for name, default in _IGNORED_INPUTS:
            if name in p and not p[name].is_linked and abs(float(p[name].default_value) - default) > 1e-6:
                self.warn(f"{where}: {name} {p[name].default_value:.3g} does not translate "
                          "(vdb_bake's surface is diffuse + GGX specular + glass)")
        if "Normal" in p and p["Normal"].is_linked:
            self.warn(f"{where}: its normal map does not translate (geometric normals are used)")
        return m

    # --- meshes ---------------------------------------------------------------------------------
    def meshes(self):
        """One OBJ per material of every visible object that evaluates to a mesh."""
        dg = self.context.evaluated_depsgraph_get()
        groups = {}  # material key -> [material, list of (3 points, 3 uvs or None)]
        for ob in self.scene.objects:
            if not self.renders(ob):
                continue
            if ob.type == "EMPTY" and ob.instance_type == "COLLECTION" and ob.instance_collection:
                self.warn(f"object '{ob.name}': a collection instance does not translate (its "
                          "collection's own objects do); left out")
                continue
            if ob.type not in _MESH_TYPES:
                if ob.type == "VOLUME" and "vdb_bake_radiance_grid" in ob:
                    continue  # a bake the add-on imported: its display, not the scene
                if ob.type in {"VOLUME", "CURVES", "POINTCLOUD", "GPENCIL", "GREASEPENCIL"}:
                    self.warn(f"object '{ob.name}': a {ob.type.lower()} object does not translate "
                              "(only surfaces are baked); left out")
                continue
            ev = ob.evaluated_get(dg)
            me = ev.to_mesh()
            if me is None:
                continue
            try:
                for ps in ob.particle_systems:
                    if ps.settings.type == "HAIR":
                        self.warn(f"object '{ob.name}': its hair ('{ps.name}') does not translate; "
                                  "left out")
                me.calc_loop_triangles()
                mw = ev.matrix_world
                flip = mw.to_3x3().determinant() < 0.0  # a mirrored object: keep the winding
                uv = me.uv_layers.active
                for uvl in me.uv_layers:
                    if uvl.active_render:
                        uv = uvl
                verts = [mw @ v.co for v in me.vertices]
                # The object's slots, as Cycles renders them: a slot linked to the object holds
                # its own material, which the mesh's list does not show.
                mats = [slot.material for slot in ob.material_slots] or list(me.materials) or [None]
                for t in me.loop_triangles:
                    mat = mats[min(t.material_index, len(mats) - 1)]
                    key = mat.name if mat else ""
                    g = groups.setdefault(key, [mat, []])
                    p = [verts[i] for i in t.vertices]
                    q = [tuple(uv.data[li].uv) for li in t.loops] if uv else None
                    if flip:
                        p = [p[0], p[2], p[1]]
                        q = [q[0], q[2], q[1]] if q else None
                    g[1].append((p, q))
            finally:
                ev.to_mesh_clear()
        entries = []
        used = set()
        for key in sorted(groups):
            mat, tris = groups[key]
            stem = _safe(key or "default")
            while stem in used:
                stem += "_"
            used.add(stem)
            jm = self.material(mat)
            textured = any(k in jm for k in ("albedo_texture", "emission_texture",
                                             "metallic_roughness_texture"))
            if textured and any(q is None for _, q in tris):
                self.warn(f"material '{key}': some of its faces have no UV map; their texture "
                          "coordinates are 0")
            fn = os.path.join(self.folder, stem + ".obj")
            with open(fn, "w", encoding="utf-8") as f:
                f.write(f"# vdb_bake add-on: material '{key}', {len(tris)} triangles, world "
                        "coordinates (metres, Y up: Blender's (x, z, -y))\n")
                for p, _ in tris:
                    for v in p:
                        f.write(f"v {v.x:.9g} {v.z:.9g} {-v.y:.9g}\n")
                if textured:
                    for _, q in tris:
                        for uvv in (q or [(0.0, 0.0)] * 3):
                            f.write(f"vt {uvv[0]:.9g} {uvv[1]:.9g}\n")
                for k in range(len(tris)):
                    a, b, c = 3 * k + 1, 3 * k + 2, 3 * k + 3
                    f.write(f"f {a}/{a} {b}/{b} {c}/{c}\n" if textured else f"f {a} {b} {c}\n")
            entries.append({"file": os.path.join(self.rel_folder, stem + ".obj"), "material": jm})
        return entries

    # --- lights ---------------------------------------------------------------------------------
    def lights(self, scene_json):
        points, spots, suns, areas = [], [], [], []
        for ob in self.scene.objects:
            if ob.type != "LIGHT" or not self.renders(ob):
                continue
            ld = ob.data
            where = f"light '{ob.name}'"
            mw = ob.matrix_world
            cx, cy, cz = (mw.col[k].to_3d() for k in range(3))
            colour = _vec(ld.color)
            if uses_nodes(ld) and not _default_light_tree(ld.node_tree):
                self.warn(f"{where}: its node tree does not translate; its colour and power are used")
            if not getattr(ld, "use_shadow", True):
                self.warn(f"{where}: Cast Shadow is off in Blender; vdb_bake's lights cast shadows")
            if ob.visible_camera:
                self.warn(f"{where}: it is visible to the camera in Blender; vdb_bake's camera "
                          "does not see lights")
            if ld.type in {"POINT", "SPOT"}:
                j = {"name": ob.name, "position": _yup(mw.translation)}
                if ld.shadow_soft_size > 0.0:
                    j["radius"] = float(ld.shadow_soft_size)
                    j["soft_falloff"] = bool(getattr(ld, "use_soft_falloff", True))
                if ld.type == "POINT":
                    j["power"] = [float(ld.energy) * c for c in colour]
                    points.append(j)
                else:
                    sx, sy = cx.length, cy.length
                    if abs(sx - sy) > 1e-6 * max(sx, sy):
                        self.warn(f"{where}: scaled unequally along X and Y, its cone is not round "
                                  "in Blender; a round cone of its Size is used")
                    j["direction"] = _yup(-cz.normalized())
                    # Blender's spot: a point light of that power masked by the cone (I = P / 4 pi).
                    j["intensity"] = [float(ld.energy) * c / (4.0 * math.pi) for c in colour]
                    j["outer_angle_deg"] = min(90.0, math.degrees(float(ld.spot_size)) / 2.0)
                    j["blend"] = float(ld.spot_blend)
                    spots.append(j)
            elif ld.type == "SUN":
                suns.append({"name": ob.name, "direction": _yup(-cz.normalized()),
                             "irradiance": [float(ld.energy) * c for c in colour],
                             "angle_deg": math.degrees(float(ld.angle))})
            elif ld.type == "AREA":
                sx, sy = cx.length, cy.length
                u = float(ld.size) * sx
                v = (float(ld.size_y) if ld.shape in ("RECTANGLE", "ELLIPSE") else float(ld.size)) * sy
                round_ = ld.shape in ("DISK", "ELLIPSE")
                if abs(u - v) <= 1e-9 * max(u, v):
                    shape = "disk" if round_ else "square"
                else:
                    shape = "ellipse" if round_ else "rectangle"
                j = {"name": ob.name, "position": _yup(mw.translation),
                     "direction": _yup(-cz.normalized()), "x_axis": _yup(cx.normalized()),
                     "shape": shape, "size": u}
                if shape in ("rectangle", "ellipse"):
                    j["size_y"] = v
                j["power"] = [float(ld.energy) * c for c in colour]
                if abs(float(ld.spread) - math.pi) > 1e-4:
                    self.warn(f"{where}: spread {math.degrees(ld.spread):.1f} degrees does not "
                              "translate; 180 (Lambertian) is used")
                areas.append(j)
        for key, value in (("point_lights", points), ("spot_lights", spots),
                           ("directional_lights", suns), ("area_lights", areas)):
            if value:
                scene_json[key] = value

    def world(self, scene_json):
        w = self.scene.world
        if w is None:
            return
        if not uses_nodes(w):
            colour = _vec(w.color)
        else:
            out = next((n for n in w.node_tree.nodes
                        if n.type == "OUTPUT_WORLD" and n.is_active_output), None)
            surf = out.inputs["Surface"] if out else None
            if surf is None or not surf.is_linked:
                return
            bg = surf.links[0].from_node
            if bg.type != "BACKGROUND":
                self.warn(f"world '{w.name}': a '{bg.bl_idname}' node into its output does not "
                          "translate; no sky is used")
                return
            if bg.inputs["Color"].is_linked or bg.inputs["Strength"].is_linked:
                self.warn(f"world '{w.name}': its Background colour or strength is linked (a sky "
                          "texture or an image); only a constant colour translates, no sky is used")
                return
            s = float(bg.inputs["Strength"].default_value)
            colour = [c * s for c in _vec(bg.inputs["Color"].default_value[:3])]
        if any(c > 0.0 for c in colour):
            scene_json["environment"] = {"radiance": colour}

    def camera(self, scene_json):
        ob = self.scene.camera
        if ob is None:
            return
        cam = ob.data
        r = self.scene.render
        w = r.resolution_x * r.pixel_aspect_x
        h = r.resolution_y * r.pixel_aspect_y
        if cam.type != "PERSP":
            kind = {"ORTHO": "an orthographic", "PANO": "a panoramic"}.get(cam.type, f"a {cam.type}")
            self.warn(f"camera '{ob.name}': {kind} camera does not translate (vdb_bake's are "
                      "perspective); the scene file has no camera")
            return
        if cam.shift_x or cam.shift_y:
            self.warn(f"camera '{ob.name}': its lens shift does not translate; it is left out")
        fit = cam.sensor_fit
        if fit == "AUTO":
            along = "width" if w >= h else "height"
            sensor = cam.sensor_width
        elif fit == "HORIZONTAL":
            along, sensor = "width", cam.sensor_width
        else:
            along, sensor = "height", cam.sensor_height
        half = math.atan(0.5 * sensor / cam.lens)  # half-angle along the fitted side
        fitted, other = (w, h) if along == "width" else (h, w)
        # vdb_bake's fov spans the shorter image side.
        half_short = half if fitted <= other else math.atan(math.tan(half) * other / fitted)
        mw = ob.matrix_world
        eye = mw.translation
        fwd = -mw.col[2].to_3d().normalized()
        up = mw.col[1].to_3d().normalized()
        scene_json["cameras"] = [{"name": ob.name, "eye": _yup(eye), "target": _yup(eye + fwd),
                                  "up": _yup(up), "fov": math.degrees(2.0 * half_short)}]

    def write(self):
        os.makedirs(self.folder, exist_ok=True)
        if abs(self.scene.unit_settings.scale_length - 1.0) > 1e-9:
            self.warn(f"scene '{self.scene.name}': Unit Scale {self.scene.unit_settings.scale_length:g} "
                      "is ignored, as Cycles ignores it: one Blender unit is one metre")
        scene_json = {"meters_per_unit": 1.0, "meshes": self.meshes()}
        self.lights(scene_json)
        self.world(scene_json)
        self.camera(scene_json)
        tmp = self.json_path + ".part"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(scene_json, f, indent=1)
        os.replace(tmp, self.json_path)
        return self.warnings


def write_scene(context, json_path):
    """Writes the scene of @p context as the vdb_bake scene file @p json_path and the folder of
    its meshes and textures beside it; returns the warnings (one line each)."""
    return _Writer(context, json_path).write()
