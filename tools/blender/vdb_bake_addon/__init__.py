"""vdb_bake for Blender: bake the open scene's global illumination with vdb_bake and import the
bake as a volume that shows the baked light; or import a bake made elsewhere (a render farm).

Install: Edit > Preferences > Add-ons > Install from Disk, the zip made by
tools/blender/make_addon_zip.py (an add-on zip with bl_info, which Blender 4.2+ installs as a
legacy add-on). Set the vdb_bake executable in the add-on's preferences. The panel is in the
3D Viewport's sidebar (N), tab "vdb_bake"; the import is also in File > Import.
docs/USER_GUIDE.md, "Opening a bake in Blender", explains what they do; "Baked light on Blender
meshes (colour attributes)" the panel's Bake light onto meshes and Restore original meshes
(mesh_light.py).
"""
import importlib
import importlib.machinery
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

import bpy
from bpy.props import BoolProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from . import mesh_light
from .bake_process import BakeProcess, ModuleBake, bake_command
from .scene_writer import write_scene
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


# The paths the add-on resolves with bpy.path.abspath take Blender's "//" (next to the .blend);
# Blender 4.5 warns for a "//" path of a property that does not say so (4.2-4.4 have no such option).
_BLEND_RELATIVE = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()


def _package():
    return __package__ or __name__


def addon_prefs(context):
    addon = context.preferences.addons.get(_package())
    return addon.preferences if addon else None


class VDBBAKE_AddonPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__ or __name__

    executable: StringProperty(
        name="vdb_bake executable", subtype="FILE_PATH", default="", options=_BLEND_RELATIVE,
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
                    "empty: Blender's own module path. Once the module is loaded, another folder "
                    "needs a restart of Blender")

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
        name="Bake file", subtype="FILE_PATH", default="//vdb_bake/bake.vdb", options=_BLEND_RELATIVE,
        description="Where the bake is written (// = next to the .blend; a temporary folder "
                    "when the file is unsaved)")
    extra_args: StringProperty(name="Extra arguments", default="",
                               description="Further vdb_bake bake flags, split as a shell does "
                                           "(quote a path with spaces); a relative path is taken "
                                           "from the bake file's folder")
    import_path: StringProperty(name="Import", subtype="FILE_PATH", default="", options=_BLEND_RELATIVE,
                                description="A vdb_bake .vdb to import")
    light_path: StringProperty(
        name="Light from", subtype="FILE_PATH", default="", options=_BLEND_RELATIVE,
        description="The bake whose light goes onto the meshes (empty: the Bake file above); it "
                    "must be a bake of this scene as the add-on exports it")
    light_tolerance: FloatProperty(
        name="Tolerance", default=0.0, min=0.0, soft_max=1.0, precision=3,
        description="Meshes are split where the baked light differs from what their corners "
                    "interpolate by more than this fraction (0: vdb_bake's default, "
                    "Cache.light_mesh's)")
    light_max_triangles: IntProperty(
        name="Triangle cap", default=0, min=0, max=2**31 - 1,
        description="Most triangles of a refined mesh (0: vdb_bake's default, Cache.light_mesh's)")
    light_refine: BoolProperty(
        name="Refine meshes", default=True,
        description="Split triangles where the light changes faster than their corners hold "
                    "(off: the triangulated mesh as it is, its corners lit)")
    light_assign_materials: BoolProperty(
        name="Assign light materials", default=True,
        description="Give the objects the variant materials (Emission of light x albedo) that "
                    "show the baked light without lights or bounces; off: the variants are made "
                    "and the originals kept")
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


def _one_line(e):
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _module_folder(prefs):
    """The module folder of the preferences as an absolute path ("" when not set), refused
    naming the setting when it is not a folder holding a vdb_bake module for this Python (the
    bake silently ran the executable instead)."""
    if prefs is None or not prefs.module_dir.strip():
        return ""
    folder = os.path.abspath(bpy.path.abspath(prefs.module_dir))
    if not os.path.exists(folder):
        raise RuntimeError(f"Python module folder: {folder} does not exist")
    if not os.path.isdir(folder):
        raise RuntimeError(f"Python module folder: {folder} is a file, not a folder")
    spec = importlib.machinery.PathFinder.find_spec("vdb_bake", [folder])
    if spec is None or spec.loader is None or not spec.origin or not os.path.isfile(spec.origin):
        raise RuntimeError(f"Python module folder: {folder} has no vdb_bake module for Blender's "
                           f"Python {sys.version_info[0]}.{sys.version_info[1]} "
                           f"(vdb_bake{importlib.machinery.EXTENSION_SUFFIXES[0]}; BUILD/python of a "
                           "vdb_bake build)")
    return folder


def _module_dir_of(module):
    return os.path.realpath(os.path.dirname(os.path.abspath(getattr(module, "__file__", None) or "")))


def _import_module(context, load=True, required=False):
    """The vdb_bake Python module, or None when it is off, or no folder is set and Blender's
    module path has none (the CLI is used then). A module folder that is not one, or another
    folder than the one the loaded module came from (a module stays loaded: Python cannot load
    a second copy of an extension), is refused with a one-line RuntimeError. load=False only
    checks the setting. required=True: for what only the module does (the light on meshes),
    whatever "Use the Python module" says."""
    prefs = addon_prefs(context)
    if prefs is not None and not prefs.use_module and not required:
        return None
    folder = _module_folder(prefs)
    loaded = sys.modules.get("vdb_bake")
    if loaded is not None:
        where = _module_dir_of(loaded)
        if folder and where != os.path.realpath(folder):
            raise RuntimeError(f"Python module folder: the vdb_bake module of {where} is loaded; "
                               f"restart Blender to use the one in {folder}")
        if not folder and where not in {os.path.realpath(os.path.abspath(p or ".")) for p in sys.path}:
            raise RuntimeError(f"Python module folder: cleared, but the vdb_bake module of {where} "
                               "is loaded; restart Blender to use Blender's module path")
        return loaded
    if not load:
        return None
    if not folder:
        try:
            return importlib.import_module("vdb_bake")
        except ImportError:
            return None
        except Exception as e:  # noqa: BLE001 -- a module that fails as it loads: one line
            raise RuntimeError(f"cannot import the vdb_bake Python module: {_one_line(e)}") from None
    # From that folder only, not whatever `import vdb_bake` finds first on sys.path.
    spec = importlib.machinery.PathFinder.find_spec("vdb_bake", [folder])
    module = importlib.util.module_from_spec(spec) if spec else None
    try:
        if module is None:
            raise ImportError("no module")
        sys.modules["vdb_bake"] = module
        spec.loader.exec_module(module)
    except Exception as e:  # noqa: BLE001 -- e.g. built for another Python, a missing library
        sys.modules.pop("vdb_bake", None)
        raise RuntimeError(f"Python module folder: cannot import vdb_bake from {folder}: "
                           f"{_one_line(e)}") from None
    return module


def _require_module(context):
    """The vdb_bake Python module for what only it does, or a one-line RuntimeError saying why
    it is not there and how to get it."""
    module = _import_module(context, required=True)
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    if module is None:
        raise RuntimeError(f"the vdb_bake Python module is not importable in Blender's Python {version}: "
                           "set the Python module folder in the add-on's preferences to BUILD/python of a "
                           f"vdb_bake build made for Python {version}")
    if not hasattr(getattr(module, "Cache", None), "light_mesh"):
        raise RuntimeError(f"the vdb_bake Python module of {_module_dir_of(module)} has no Cache.light_mesh "
                           "(built before it): rebuild vdb_bake")
    return module


# vdb_bake bake's options the add-on gives itself (bake_command), and where to set them instead.
_PANEL_FLAGS = {
    "-o": "is the panel's Bake file",
    "--output": "is the panel's Bake file",
    "--resolution": "is the panel's Resolution",
    "--voxel-size": "excludes the panel's Resolution (--resolution), which the add-on always gives",
    "--photons": "is the panel's Photons",
    "--seed": "is the panel's Seed",
    "--threads": "is the Threads setting of the add-on's preferences",
    "--quiet": "excludes --verbose, with which the add-on reads the bake's progress",
    "--verbose": "is given by the add-on already (it reads the bake's progress)",
}
# Options of vdb_bake bake that name a file it writes.
_OUTPUT_FLAGS = ("--stats", "--dump-photons", "--shard")


def _extra_outputs(args, cwd):
    """The files the Extra arguments make vdb_bake write, (flag, absolute path), a relative path
    taken from @cwd (the folder the bake runs in) and // from the .blend's."""
    found = []
    for i, a in enumerate(args):
        flag, _, value = a.partition("=")
        if flag not in _OUTPUT_FLAGS:
            continue
        if not _:
            value = args[i + 1] if i + 1 < len(args) else ""
        if value and not value.startswith("-"):
            # Not normalised: "sym/.." is where the symlink leads, not the folder sym is in.
            found.append((flag, os.path.join(cwd, bpy.path.abspath(value))))
    return found


# The data-blocks that name a file of their own, and how a message calls them.
_FILE_DATA = (("libraries", "the linked library"), ("images", "the image"), ("fonts", "the font"),
              ("sounds", "the sound"), ("movieclips", "the movie clip"), ("volumes", "the volume"),
              ("cache_files", "the cache file"), ("texts", "the text"))


def _numbered(path):
    """A pattern for every file of a numbered series whose one file is @path: an image sequence
    or volume sequence (the last run of digits of the name, any number), UDIM/UVTILE tiles (the
    token, or the digits that stand for it)."""
    folder, name = os.path.split(path)
    for token, digits in (("<UDIM>", r"\d{4}"), ("<UVTILE>", r"u\d+_v\d+")):
        if token in name:
            head, _, tail = name.partition(token)
            return folder, re.compile(re.escape(head) + digits + re.escape(tail) + r"\Z")
    m = list(re.finditer(r"\d+", os.path.splitext(name)[0]))
    if not m:
        return None
    a, b = m[-1].span()
    return folder, re.compile(re.escape(name[:a]) + r"\d+" + re.escape(name[b:]) + r"\Z")


def _scene_files():
    """The files the open scene is made of, (what, absolute path, numbered pattern or None): the
    .blend, every file a data-block reads (linked libraries, images, fonts, sounds, movie clips,
    volumes such as an imported bake, Alembic/USD caches, texts; not packed ones; every frame of
    a sequence and every UDIM tile), the sequencer's strips and the modifiers' cache files."""
    files = []

    def add(what, path, library=None, numbered=False):
        if path:
            path = os.path.abspath(bpy.path.abspath(path, library=library))
            files.append((what, path, _numbered(path) if numbered else None))

    if bpy.data.filepath:
        add("the open .blend", bpy.data.filepath)
    for collection, what in _FILE_DATA:
        for block in getattr(bpy.data, collection, ()):
            if getattr(block, "packed_file", None) or getattr(block, "is_in_memory", False):
                continue
            source = getattr(block, "source", "FILE")
            if source not in ("FILE", "SEQUENCE", "TILED", "MOVIE"):
                continue  # a generated image, a viewer's result: no file
            numbered = source in ("SEQUENCE", "TILED") or getattr(block, "is_sequence", False)
            add(f"{what} {block.name}", getattr(block, "filepath", ""), getattr(block, "library", None), numbered)
    for sc in bpy.data.scenes:
        editor = sc.sequence_editor
        strips = getattr(editor, "strips_all", None) or getattr(editor, "sequences_all", None) or ()
        for strip in strips:
            for element in getattr(strip, "elements", ()) or ():
                add(f"the strip {strip.name}", os.path.join(getattr(strip, "directory", ""), element.filename))
            add(f"the strip {strip.name}", getattr(strip, "filepath", ""))
    for obj in bpy.data.objects:
        for mod in obj.modifiers:
            add(f"the modifier {mod.name} of {obj.name}", getattr(mod, "filepath", ""))
    return files


def _same_file(a, b):
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _check_extra_outputs(args, cwd):
    """Refuses Extra arguments that would write over a file the scene is made of (vdb_bake sees
    only the scene file the add-on writes, so its own check cannot know the .blend or the
    original images)."""
    outputs = _extra_outputs(args, cwd)
    if not outputs:
        return
    scene_files = _scene_files()
    for flag, path in outputs:
        real = os.path.realpath(path)
        for what, file, numbered in scene_files:
            series = numbered and os.path.realpath(numbered[0]) == os.path.dirname(real) and \
                numbered[1].match(os.path.basename(real))
            if series or _same_file(path, file):
                raise RuntimeError(f"Extra arguments: {flag} {real} would replace {what}")


def _extra_args(settings):
    """Extra arguments split as a shell does; refused (one line) when they do not parse or hold
    an option with which vdb_bake prints and exits without baking (a "baked" report over the
    last bake's file)."""
    text = settings.extra_args
    try:
        args = shlex.split(text)
    except ValueError as e:
        raise RuntimeError(f"Extra arguments: {_one_line(e).lower()} in: {text.strip()}") from None
    for a in args:
        flag = a.split("=", 1)[0] if a.startswith("--") else a[:2] if a.startswith("-") else None
        if flag in _PANEL_FLAGS:  # vdb_bake's own message would be "At Most 1 required but received 2"
            raise RuntimeError(f"Extra arguments: {flag} {_PANEL_FLAGS[flag]}")
        if a in ("-h", "--help") or a.startswith("--help=") or (a.startswith("-h") and a[:2] != "--"):
            raise RuntimeError(f"Extra arguments: {a} makes vdb_bake print its help and exit "
                               "without baking (the options: `vdb_bake bake --help`)")
        if a == "--version" or a.startswith("--version="):
            raise RuntimeError(f"Extra arguments: {a} is not a bake option (`vdb_bake --version` "
                               "prints the version and exits)")
    return args


def _file_state(path):
    """What tells a file rewritten by this bake from the one before it (None: no file)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_mtime_ns, st.st_size)


def _module_check(module):
    def check(path):
        try:  # the cache's structure, metadata, layer values and their checksums
            module.Cache.load(path)
        except module.Error as e:
            raise BakeImportError(f"vdb_bake: error: {_one_line(e)}") from None
        except Exception as e:  # noqa: BLE001 -- an internal failure: still one line
            raise BakeImportError(f"vdb_bake: error: {path}: {_one_line(e)}") from None
    return check


def _inspect_check(exe):
    def check(path):
        # `vdb_bake inspect` walks the file's structure and reads every grid (a compressed block
        # that does not decompress) and, for a cache, loads it (metadata, values, checksums).
        try:
            r = subprocess.run([exe, "inspect", path], stdin=subprocess.DEVNULL,
                               capture_output=True, text=True, errors="replace")
        except OSError as e:
            raise BakeImportError(f"cannot run {exe}: {e.strerror or e}") from None
        if r.returncode != 0:
            tail = [l for l in r.stderr.splitlines() if l.strip()]
            raise BakeImportError(tail[-1] if tail else
                                  f"{exe} inspect {path}: exited with code {r.returncode}")
    return check


def _import_check(context):
    """(check, warning): vdb_bake's own check of a file to import, through the Python module
    when the bake would use it, else the executable; without either, no check and why (the
    operator's report says so)."""
    module = _import_module(context)
    if module is not None:
        return _module_check(module), None
    try:
        exe = _resolve_executable(context)
    except RuntimeError as e:
        return None, str(e)
    return _inspect_check(exe), None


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
    then stayed behind) and what the export itself would replace: one line naming the file.
    Returns the folders it created, deepest first (removed again when the bake fails)."""
    if not output.lower().endswith(".vdb"):
        raise RuntimeError(f"Bake file: {output} must end in .vdb (the bake is an OpenVDB file)")
    if os.path.isdir(output):
        raise RuntimeError(f"Bake file: {output} is a directory")
    if bpy.data.filepath and os.path.abspath(bpy.data.filepath) in (output, scene_file):
        raise RuntimeError(f"Bake file: {output} would replace the open .blend")
    if os.path.lexists(scene_file) and not _exported_by_a_bake(scene_file, output):
        raise RuntimeError(f"{scene_file}: exists and is not the scene export of {os.path.basename(output)}; "
                           "the add-on exports the scene there: move it or choose another bake file")
    scene_folder = os.path.splitext(scene_file)[0]
    if os.path.lexists(scene_folder) and not (os.path.lexists(scene_file) and
                                              os.path.isdir(scene_folder) and
                                              _exported_by_a_bake(scene_file, output)):
        raise RuntimeError(f"{scene_folder}: exists and is not the scene export of "
                           f"{os.path.basename(output)}; the add-on writes the scene's meshes there: "
                           "move it or choose another bake file")
    folder = os.path.dirname(output)
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise RuntimeError(f"Bake file: {folder} is a file, not a folder")
    created = []
    f = folder
    while f and not os.path.lexists(f) and os.path.dirname(f) != f:
        created.append(f)
        f = os.path.dirname(f)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        _remove_folders(created)
        raise RuntimeError(f"Bake file: cannot create the folder {folder}: {e.strerror or e}") from e
    return created


def _remove_folders(folders):
    """Removes the folders a failed bake created (deepest first), when they are still empty."""
    for f in folders:
        try:
            os.rmdir(f)
        except OSError:  # gone, or something was put there: kept
            return


class _BakeJob:
    """The scene written (scene_writer.py), then the vdb_bake process; shared by the modal and
    the synchronous paths."""

    def __init__(self, context):
        s = context.scene.vdb_bake
        lit = [ob.name for ob in context.scene.objects if mesh_light.ORIGINAL_MESH in ob]
        if lit:  # their light materials would be baked as emitters, their baked meshes as the scene
            raise RuntimeError(f"{len(lit)} objects carry baked light ({', '.join(sorted(lit)[:3])}"
                               f"{', ...' if len(lit) > 3 else ''}): Restore original meshes first")
        extra = _extra_args(s)
        # Extra arguments are CLI flags: only the executable takes them.
        module = _import_module(context, load=not extra)
        if extra:
            module = None
        exe = None if module else _resolve_executable(context)
        self.output = _output_path(s)
        # The scene file and the folder of its meshes and textures (scene_writer.py).
        self.scene_file = os.path.splitext(self.output)[0] + "_scene.json"
        self.scene_folder = os.path.splitext(self.scene_file)[0]
        self._previous = []  # (kept aside, original) of the last bake's scene file and folder
        self.warnings = []
        # The bake runs in the bake file's folder: a relative path in Extra arguments is next to it.
        _check_extra_outputs(extra, os.path.dirname(self.output))
        self._created_folders = _check_output(self.output, self.scene_file)
        try:
            self._start(context, s, module, exe, extra)
        except BaseException as e:
            self.discard()
            if isinstance(e, OSError):  # moving the last export aside: one line, no traceback
                raise RuntimeError(f"{e.filename or self.scene_file}: {e.strerror or e}") from None
            raise

    def _start(self, context, s, module, exe, extra):
        # The scene file and its folder are this job's to remove when the bake fails (discard):
        # nothing is left. A re-bake's replace the last bake's, which are kept aside until the
        # new bake is written and put back when it fails, so the old .vdb keeps the scene it was
        # baked from.
        for path in (self.scene_file, self.scene_folder):
            if os.path.lexists(path):
                folder, name = os.path.split(path)
                previous = os.path.join(folder, f".{name}.previous")
                if os.path.isdir(previous) and not os.path.islink(previous):
                    shutil.rmtree(previous)
                os.replace(path, previous)
                self._previous.append((previous, path))
        # Read from Blender itself: evaluated meshes, Principled materials and their textures,
        # every light type, the world colour and the camera, in Y-up metres (scene_writer.py).
        try:
            self.warnings = write_scene(context, self.scene_file)
        except OSError as e:
            raise RuntimeError(f"{e.filename or self.scene_file}: {e.strerror or e}") from None
        prefs = addon_prefs(context)
        threads = prefs.threads if prefs else 0
        # A run that exits 0 must have (re)written the bake: compared in wrote_output().
        self._output_before = _file_state(self.output)
        if module:
            self.engine = f"python module {module.__file__}"
            self.process = ModuleBake(module, self.scene_file, self.output, s.resolution,
                                      s.photons, s.seed, threads)
        else:
            self.engine = exe
            cmd = bake_command(exe, self.scene_file, self.output, s.resolution, s.photons, s.seed,
                               threads, extra)
            self.process = BakeProcess(cmd, cwd=os.path.dirname(self.output))

    def wrote_output(self):
        """True when the bake file is there and is not the one that was there before this run
        (an executable that exits 0 without baking left the last bake, or nothing)."""
        state = _file_state(self.output)
        return state is not None and state != self._output_before and os.path.isfile(self.output)

    def discard(self):
        """Removes the scene file and folder this job wrote and puts the last bake's back, and
        removes the folders it created (the bake failed or was cancelled)."""
        try:
            os.remove(self.scene_file)
        except FileNotFoundError:
            pass
        shutil.rmtree(self.scene_folder, ignore_errors=True)
        for previous, path in self._previous:
            os.replace(previous, path)
        self._previous = []
        _remove_folders(self._created_folders)
        self._created_folders = []

    def commit(self):
        """The bake is written: the last bake's scene file and folder are not needed any more."""
        for previous, _ in self._previous:
            if os.path.isdir(previous) and not os.path.islink(previous):
                shutil.rmtree(previous, ignore_errors=True)
            else:
                try:
                    os.remove(previous)
                except FileNotFoundError:
                    pass
        self._previous = []


def _report_warnings(op, job):
    """What the scene writer could not translate, one line each in Blender's report."""
    for w in job.warnings:
        op.report({"WARNING"}, f"vdb_bake: {w}")


def _finish(op, context, job):
    s = context.scene.vdb_bake
    error = job.process.error
    if job.process.returncode == 0 and not job.wrote_output():
        error = f"vdb_bake exited without writing {job.output}"
    if job.process.returncode != 0 or not job.wrote_output():
        job.discard()
        s.status = f"failed: {error}"
        # error is vdb_bake's own line ("vdb_bake: error: ..."): not prefixed twice.
        op.report({"ERROR"}, error)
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
    """Write the scene as a vdb_bake scene file (read from Blender: meshes, materials, lights,
    world, camera), bake its global illumination with vdb_bake and import the bake as a volume
    showing the baked light"""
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
            s.progress, s.status = 0.0, f"refused: {e}"
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        _report_warnings(self, job)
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
            s = context.scene.vdb_bake
            s.progress, s.status = 0.0, f"refused: {e}"
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        _report_warnings(self, self._job)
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

    filepath: StringProperty(subtype="FILE_PATH", options=_BLEND_RELATIVE)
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
            check, unchecked = _import_check(context)
            obj = import_bake(context, path, self.meters_per_unit, check=check)
        except (BakeImportError, RuntimeError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        done = f"imported {obj.name} (radiance grid {obj['vdb_bake_radiance_grid']})"
        context.scene.vdb_bake.status = done  # not the last bake's status
        if unchecked:  # said, not silent: vdb_bake's check of the file did not run
            self.report({"WARNING"}, f"{done} without vdb_bake's check of "
                                     f"{os.path.abspath(bpy.path.abspath(path))}: {unchecked}")
        else:
            self.report({"INFO"}, done)
        return {"FINISHED"}

    def invoke(self, context, event):
        if self.filepath or context.scene.vdb_bake.import_path:
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}


def _bake_of_this_scene(context, module, path):
    """The bake at @path through the module, checked against the open scene as the add-on
    exports it (written to a temporary folder by scene_writer, as a bake would): a bake of
    another scene, or of this one before it changed, is refused by Cache.load's own check."""
    folder = tempfile.mkdtemp(prefix="vdb_bake_light_")
    try:
        scene_file = os.path.join(folder, "scene.json")
        try:
            write_scene(context, scene_file)
        except OSError as e:
            raise RuntimeError(f"{e.filename or scene_file}: {e.strerror or e}") from None
        try:
            return module.Cache.load(path, module.Scene.load(scene_file))
        except module.Error as e:
            text = _one_line(e)
            if "baked from a different scene" in text:
                text = (f"{path}: not a bake of this scene as it is now (baked from another scene, or "
                        "before the scene changed); bake it again, or pick its bake")
            raise RuntimeError(f"vdb_bake: error: {text}") from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


class VDBBAKE_OT_light_meshes(bpy.types.Operator):
    """Write the baked light onto the scene's mesh objects as a colour attribute (vdb_bake_light:
    E/pi per face corner, linear), splitting triangles where the light changes faster than the
    corners hold, and give them material variants that show it (Emission of light x albedo) in
    EEVEE and Cycles without lights or bounces. Each object gets a new mesh; its original is
    kept (fake user) and Restore puts it back"""
    bl_idname = "vdb_bake.light_meshes"
    bl_label = "Bake light onto meshes"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Bake", subtype="FILE_PATH", default="", options=_BLEND_RELATIVE,
                             description="The bake (empty: the panel's Light from, else its Bake file)")
    tolerance: FloatProperty(name="Tolerance", default=0.0, min=0.0, precision=3,
                             description="As the panel's (0: vdb_bake's default)")
    max_triangles: IntProperty(name="Triangle cap", default=0, min=0, max=2**31 - 1,
                               description="As the panel's (0: vdb_bake's default)")
    refine: BoolProperty(name="Refine meshes", default=True)
    assign_materials: BoolProperty(name="Assign light materials", default=True)

    def _setting(self, name, panel_name, settings):
        return getattr(self, name) if self.properties.is_property_set(name) else getattr(settings, panel_name)

    def execute(self, context):
        s = context.scene.vdb_bake
        tolerance = self._setting("tolerance", "light_tolerance", s)
        cap = self._setting("max_triangles", "light_max_triangles", s)
        refine = self._setting("refine", "light_refine", s)
        assign = self._setting("assign_materials", "light_assign_materials", s)
        wm = context.window_manager
        try:
            module = _require_module(context)
            path = self.filepath or s.light_path
            path = os.path.abspath(bpy.path.abspath(path)) if path else _output_path(s)
            if not os.path.exists(path):
                raise RuntimeError(f"{path}: no such file (bake the scene first, or pick its bake)")
            if not os.path.isfile(path):
                raise RuntimeError(f"{path}: not a regular file")
            prefs = addon_prefs(context)
            wm.progress_begin(0, 100)

            def progress(ob, i, n):
                print(f"vdb_bake: light on {ob.name} ({i + 1}/{n})", flush=True)
                wm.progress_update(int(100 * i / max(n, 1)))
            try:
                objects, tris, variants = mesh_light.bake_onto_meshes(
                    context, lambda: _bake_of_this_scene(context, module, path), module,
                    tolerance=tolerance or None, max_triangles=cap or None, refine=refine,
                    assign_variants=assign, threads=prefs.threads if prefs else 0, progress=progress)
            finally:
                wm.progress_end()
        except (RuntimeError, mesh_light.MeshLightError) as e:
            s.status = f"light on meshes refused: {e}"
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        except Exception as e:  # noqa: BLE001 -- an internal failure (the scene is as it was): one line
            s.status = f"light on meshes failed: {type(e).__name__}: {_one_line(e)}"
            self.report({"ERROR"}, f"vdb_bake: internal error: {type(e).__name__}: {_one_line(e)}")
            return {"CANCELLED"}
        done = (f"vdb_bake: the light of {os.path.basename(path)} on {len(objects)} objects "
                f"({tris} triangles, attribute {mesh_light.LIGHT_ATTRIBUTE}); {len(variants)} light materials"
                + ("" if assign else " made, the originals kept"))
        s.status = done
        self.report({"INFO"}, done)
        return {"FINISHED"}


class VDBBAKE_OT_restore_meshes(bpy.types.Operator):
    """Put back the original meshes, materials and modifiers of the objects that carry baked
    light (Bake light onto meshes); the baked meshes go when nothing uses them"""
    bl_idname = "vdb_bake.restore_meshes"
    bl_label = "Restore original meshes"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        n = sum(mesh_light.restore(ob) for ob in context.scene.objects)
        self.report({"INFO"}, f"vdb_bake: {n} objects have their original meshes back")
        return {"FINISHED"}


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
        col.separator()
        col.label(text="Baked light on meshes")
        col.prop(s, "light_path")
        col.prop(s, "light_tolerance")
        col.prop(s, "light_max_triangles")
        col.prop(s, "light_refine")
        col.prop(s, "light_assign_materials")
        col.operator(VDBBAKE_OT_light_meshes.bl_idname, icon="VPAINT_HLT")
        col.operator(VDBBAKE_OT_restore_meshes.bl_idname, icon="LOOP_BACK")


def _menu_import(self, context):
    self.layout.operator(VDBBAKE_OT_import.bl_idname, text="vdb_bake bake (.vdb)")


_classes = (VDBBAKE_AddonPreferences, VDBBAKE_Settings, VDBBAKE_OT_bake, VDBBAKE_OT_import,
            VDBBAKE_OT_light_meshes, VDBBAKE_OT_restore_meshes, VDBBAKE_PT_panel)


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
