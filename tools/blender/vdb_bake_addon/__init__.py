"""vdb_bake for Blender: bake the open scene's global illumination with vdb_bake and import the
bake as a volume that shows the baked light; or import a bake made elsewhere (a render farm).

Install: Edit > Preferences > Add-ons > Install from Disk, the zip made by
tools/blender/make_addon_zip.py (an add-on zip with bl_info, which Blender 4.2+ installs as a
legacy add-on). Set the vdb_bake executable in the add-on's preferences. The panel is in the
3D Viewport's sidebar (N), tab "vdb_bake"; both operators are also in File > Import.
docs/USER_GUIDE.md, "Opening a bake in Blender", explains what they do.
"""
import importlib
import os
import shutil
import sys
import tempfile
import time

import bpy
from bpy.props import BoolProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from .bake_process import BakeProcess, ModuleBake, bake_command
from .vdb_meta import read_file_metadata
from .volume_import import BakeImportError, import_bake

bl_info = {
    "name": "vdb_bake",
    "author": "vdb_bake",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D Viewport > Sidebar > vdb_bake; File > Import > vdb_bake bake",
    "description": "Bake global illumination with vdb_bake and import it as a volume",
    "category": "Render",
}


def _package():
    return __package__ or __name__


def addon_prefs(context):
    addon = context.preferences.addons.get(_package())
    return addon.preferences if addon else None


class VDBBAKE_AddonPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__ or __name__

    executable: StringProperty(
        name="vdb_bake executable", subtype="FILE_PATH", default="",
        description="Path to the vdb_bake program (empty: `vdb_bake` on the PATH)")
    threads: IntProperty(name="Threads", default=0, min=0, max=65536,
                         description="vdb_bake --threads (0 = all cores)")
    use_module: BoolProperty(
        name="Use the Python module", default=True,
        description="Bake in Blender's process with `import vdb_bake` when it can be imported "
                    "(no Extra arguments); otherwise run the executable")
    module_dir: StringProperty(
        name="Python module folder", subtype="DIR_PATH", default="",
        description="Folder holding the vdb_bake module (BUILD/python of a vdb_bake build); "
                    "empty: Blender's own module path")

    def draw(self, context):
        self.layout.prop(self, "executable")
        self.layout.prop(self, "threads")
        self.layout.prop(self, "use_module")
        self.layout.prop(self, "module_dir")


class VDBBAKE_Settings(bpy.types.PropertyGroup):
    resolution: IntProperty(name="Resolution", default=128, min=2, max=32768,
                            description="Voxels along the scene's longest axis (--resolution)")
    photons: IntProperty(name="Photons", default=1000000, min=1, max=2**31 - 1,
                         description="Photons emitted (--photons)")
    seed: IntProperty(name="Seed", default=1, min=0, description="Random seed (--seed)")
    output: StringProperty(
        name="Bake file", subtype="FILE_PATH", default="//vdb_bake/bake.vdb",
        description="Where the bake is written (// = next to the .blend; a temporary folder "
                    "when the file is unsaved)")
    extra_args: StringProperty(name="Extra arguments", default="",
                               description="Further vdb_bake bake flags, space-separated")
    import_path: StringProperty(name="Import", subtype="FILE_PATH", default="",
                                description="A vdb_bake .vdb to import")
    progress: FloatProperty(name="Progress", default=0.0, min=0.0, max=1.0, subtype="FACTOR")
    status: StringProperty(name="Status", default="")


def _resolve_executable(context):
    prefs = addon_prefs(context)
    exe = bpy.path.abspath(prefs.executable) if prefs and prefs.executable else ""
    if not exe:
        exe = shutil.which("vdb_bake") or ""
    if not exe or not os.path.isfile(exe) or not os.access(exe, os.X_OK):
        raise RuntimeError("vdb_bake executable not found: set it in the add-on's preferences"
                           + (f" ({exe} is not an executable file)" if exe else ""))
    return exe


def _import_module(context):
    """The vdb_bake Python module, or None when it is off or cannot be imported (the CLI is
    used then)."""
    prefs = addon_prefs(context)
    if prefs is not None and not prefs.use_module:
        return None
    folder = bpy.path.abspath(prefs.module_dir) if prefs and prefs.module_dir else ""
    if folder and os.path.isdir(folder) and folder not in sys.path:
        sys.path.insert(0, folder)
    try:
        return importlib.import_module("vdb_bake")
    except ImportError:
        return None


def _output_path(settings):
    path = settings.output
    if not path.strip():  # not the default, silently: the field was cleared
        raise RuntimeError("Bake file: empty (give a .vdb path; // = next to the .blend)")
    if path.startswith("//") and not bpy.data.filepath:
        path = os.path.join(tempfile.gettempdir(), "vdb_bake", path[2:])
    return os.path.abspath(bpy.path.abspath(path))


def _exported_by_a_bake(scene_file, output):
    """True when scene_file is the scene export of the bake at output (so a new bake replaces
    it); a file of that name the add-on did not write is the user's."""
    try:
        meta = read_file_metadata(output)
    except Exception:  # noqa: BLE001 -- unreadable or not ours: the file is kept
        return False
    recorded = meta.get("scene_file", "")
    return bool(recorded) and os.path.abspath(recorded) == os.path.abspath(scene_file)


def _check_output(output, scene_file):
    """Refuses, before anything is exported, what vdb_bake would refuse after the export (which
    then stayed behind) and what the export itself would replace: one line naming the file."""
    if not output.lower().endswith(".vdb"):
        raise RuntimeError(f"Bake file: {output} must end in .vdb (the bake is an OpenVDB file)")
    if os.path.isdir(output):
        raise RuntimeError(f"Bake file: {output} is a directory")
    if bpy.data.filepath and os.path.abspath(bpy.data.filepath) in (output, scene_file):
        raise RuntimeError(f"Bake file: {output} would replace the open .blend")
    if os.path.lexists(scene_file) and not _exported_by_a_bake(scene_file, output):
        raise RuntimeError(f"{scene_file}: exists and is not the scene export of {os.path.basename(output)}; "
                           "the add-on exports the scene there: move it or choose another bake file")
    folder = os.path.dirname(output)
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise RuntimeError(f"Bake file: {folder} is a file, not a folder")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        raise RuntimeError(f"Bake file: cannot create the folder {folder}: {e.strerror or e}") from e


class _BakeJob:
    """Export, then the vdb_bake process; shared by the modal and the synchronous paths."""

    def __init__(self, context):
        s = context.scene.vdb_bake
        # Extra arguments are CLI flags: only the executable takes them.
        module = None if s.extra_args.strip() else _import_module(context)
        exe = None if module else _resolve_executable(context)
        self.output = _output_path(s)
        self.scene_file = os.path.splitext(self.output)[0] + "_scene.glb"
        _check_output(self.output, self.scene_file)
        # The export is this job's to remove when the bake fails (discard): no file is left. A
        # re-bake's export replaces the last bake's, which is kept aside until the new bake is
        # written and put back when it fails, so the old .vdb keeps the scene it was baked from.
        self._new_scene_file = not os.path.lexists(self.scene_file)
        self._previous_scene_file = None
        if not self._new_scene_file:
            folder, name = os.path.split(self.scene_file)
            self._previous_scene_file = os.path.join(folder, f".{name}.previous")
            os.replace(self.scene_file, self._previous_scene_file)
        # Blender's glTF exporter: Y-up (export_yup, its default), metres, lights included
        # (KHR_lights_punctual) and cameras; emissive materials as emissive factor/strength.
        try:
            res = bpy.ops.export_scene.gltf(filepath=self.scene_file, export_format="GLB",
                                            export_lights=True, export_cameras=True,
                                            export_yup=True, export_apply=True, use_selection=False)
        except RuntimeError:
            res = None
        if res != {"FINISHED"} or not os.path.isfile(self.scene_file):
            self.discard()
            raise RuntimeError(f"glTF export to {self.scene_file} failed")
        prefs = addon_prefs(context)
        threads = prefs.threads if prefs else 0
        if module:
            self.engine = f"python module {module.__file__}"
            self.process = ModuleBake(module, self.scene_file, self.output, s.resolution,
                                      s.photons, s.seed, threads)
        else:
            self.engine = exe
            cmd = bake_command(exe, self.scene_file, self.output, s.resolution, s.photons, s.seed,
                               threads, s.extra_args.split())
            try:
                self.process = BakeProcess(cmd)
            except RuntimeError:
                self.discard()
                raise

    def discard(self):
        """Removes the scene export this job made and puts the last bake's back (the bake failed
        or was cancelled)."""
        try:
            os.remove(self.scene_file)
        except FileNotFoundError:
            pass
        if self._previous_scene_file:
            os.replace(self._previous_scene_file, self.scene_file)
            self._previous_scene_file = None

    def commit(self):
        """The bake is written: the last bake's scene export is not needed any more."""
        if self._previous_scene_file:
            try:
                os.remove(self._previous_scene_file)
            except FileNotFoundError:
                pass
            self._previous_scene_file = None


def _finish(op, context, job):
    s = context.scene.vdb_bake
    if job.process.returncode != 0:
        job.discard()
        s.status = f"failed: {job.process.error}"
        # error is vdb_bake's own line ("vdb_bake: error: ..."): not prefixed twice.
        op.report({"ERROR"}, job.process.error)
        return {"CANCELLED"}
    job.commit()
    try:
        obj = import_bake(context, job.output)
    except BakeImportError as e:
        s.status = f"import failed: {e}"
        op.report({"ERROR"}, str(e))
        return {"CANCELLED"}
    s.progress, s.status = 1.0, f"baked {os.path.basename(job.output)}"
    op.report({"INFO"}, f"vdb_bake: baked {job.output}, imported as {obj.name}")
    return {"FINISHED"}


class VDBBAKE_OT_bake(bpy.types.Operator):
    """Export the scene as glTF, bake its global illumination with vdb_bake and import the
    bake as a volume showing the baked light"""
    bl_idname = "vdb_bake.bake"
    bl_label = "Bake GI with vdb_bake"
    bl_options = {"REGISTER"}

    _timer = None
    _job = None

    # Synchronous: what runs in background mode (blender -b, the bpy module), where no event
    # loop delivers the modal operator's timer events; progress goes to stdout.
    def execute(self, context):
        s = context.scene.vdb_bake
        try:
            job = _BakeJob(context)
        except RuntimeError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        last = None
        while job.process.poll():
            if job.process.status != last:
                last = job.process.status
                print(f"vdb_bake: {100 * job.process.fraction:.0f}% {last}", flush=True)
            s.progress, s.status = job.process.fraction, job.process.status
            wm.progress_update(int(100 * job.process.fraction))
            time.sleep(0.1)
        wm.progress_end()
        self.fractions = list(job.process.fractions)
        return _finish(self, context, job)

    # Interactive: a modal operator polling the process from a timer; progress in the status
    # bar, the window's progress indicator and the panel. Esc cancels the bake.
    def invoke(self, context, event):
        if context.window is None:
            return self.execute(context)
        try:
            self._job = _BakeJob(context)
        except RuntimeError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        wm = context.window_manager
        if self._timer:
            wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        s = context.scene.vdb_bake
        p = self._job.process
        if event.type == "ESC":
            p.cancel()
            self._job.discard()
            self._end(context)
            s.status = "cancelled"
            self.report({"WARNING"}, "vdb_bake: bake cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        running = p.poll()
        s.progress, s.status = p.fraction, p.status
        context.window_manager.progress_update(int(100 * p.fraction))
        context.workspace.status_text_set(f"vdb_bake: {100 * p.fraction:.0f}% {p.status} (Esc cancels)")
        for area in context.screen.areas:
            area.tag_redraw()
        if running:
            return {"RUNNING_MODAL"}
        self._end(context)
        return _finish(self, context, self._job)


class VDBBAKE_OT_import(bpy.types.Operator):
    """Import a vdb_bake bake (.vdb) as a volume that shows the baked light, in the scene's
    frame (for bakes made elsewhere, e.g. on a render farm)"""
    bl_idname = "vdb_bake.import_bake"
    bl_label = "Import vdb_bake bake"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.vdb", options={"HIDDEN"})
    meters_per_unit: FloatProperty(
        name="Metres per unit", default=0.0, min=0.0,
        description="Scale of the bake's scene units (0: from the file's metadata)")

    def execute(self, context):
        path = self.filepath or context.scene.vdb_bake.import_path
        if not path:
            self.report({"ERROR"}, "no .vdb file given")
            return {"CANCELLED"}
        try:
            obj = import_bake(context, path, self.meters_per_unit)
        except BakeImportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"imported {obj.name} (radiance grid {obj['vdb_bake_radiance_grid']})")
        return {"FINISHED"}

    def invoke(self, context, event):
        if self.filepath or context.scene.vdb_bake.import_path:
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}


class VDBBAKE_PT_panel(bpy.types.Panel):
    bl_label = "vdb_bake"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "vdb_bake"

    def draw(self, context):
        s = context.scene.vdb_bake
        col = self.layout.column()
        col.prop(s, "resolution")
        col.prop(s, "photons")
        col.prop(s, "seed")
        col.prop(s, "output")
        col.prop(s, "extra_args")
        col.operator(VDBBAKE_OT_bake.bl_idname, icon="RENDER_STILL")
        if s.status:
            col.prop(s, "progress", text=s.status, slider=True)
        col.separator()
        col.prop(s, "import_path")
        col.operator(VDBBAKE_OT_import.bl_idname, icon="IMPORT")


def _menu_import(self, context):
    self.layout.operator(VDBBAKE_OT_import.bl_idname, text="vdb_bake bake (.vdb)")


_classes = (VDBBAKE_AddonPreferences, VDBBAKE_Settings, VDBBAKE_OT_bake, VDBBAKE_OT_import,
            VDBBAKE_PT_panel)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.vdb_bake = PointerProperty(type=VDBBAKE_Settings)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    del bpy.types.Scene.vdb_bake
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
