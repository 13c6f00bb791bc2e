"""Packs tools/blender/vdb_bake_addon/ into an installable add-on zip (Blender 4.2+: Preferences >
Add-ons > Install from Disk).
Usage: python3 tools/blender/make_addon_zip.py OUT.zip"""
import os
import sys
import zipfile

here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "vdb_bake_addon")
out = sys.argv[1] if len(sys.argv) > 1 else "vdb_bake_addon.zip"
with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
    for name in sorted(os.listdir(here)):
        if name.endswith(".py"):
            z.write(os.path.join(here, name), f"vdb_bake_addon/{name}")
print(f"wrote {out}")
