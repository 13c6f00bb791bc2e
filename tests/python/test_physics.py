"""The analytic cases of tests/photons/photon_physics_test.cpp again, built as numpy arrays and
baked and queried through the Python module: a point light over a black plane (inverse square
times cosine) and closed boxes (all emitted power absorbed; a furnace)."""
import math

import numpy as np

import vdb_bake


def quad_mesh(corners):
    """Vertices and the two triangles (0 1 2, 0 2 3) of each quad, counter-clockwise = front."""
    v = np.asarray(corners, dtype=np.float32).reshape(-1, 3)
    tris = []
    for q in range(len(v) // 4):
        b = 4 * q
        tris += [[b, b + 1, b + 2], [b, b + 2, b + 3]]
    return v, np.asarray(tris, dtype=np.uint32)


def test_point_light_over_black_plane_matches_inverse_square_cosine():
    # photon_physics_test.cpp, PointLightOverBlackPlaneMatchesInverseSquareCosine: the same
    # scene, photons, resolution, radius and tolerance (3 %; 1.6e7 photons, kernel h = 0.15: at
    # rho = 1 a kernel holds ~16000 photons, 1 sigma ~ 0.75 %, blur bias <= 0.85 %).
    L, r, watts = 4.0, 1.0, 4 * math.pi * 10.0  # E = 10 W/m^2 straight below
    v, t = quad_mesh([[-L, -L, 0], [L, -L, 0], [L, L, 0], [-L, L, 0]])
    scene = vdb_bake.Scene.from_arrays(
        v, t, materials=[{"name": "black", "albedo": (0, 0, 0)}],
        point_lights=[{"position": (0, 0, r), "power": (watts,) * 3}], name="plane")
    cache = vdb_bake.bake(scene, photons=16_000_000, resolution=128,
                          radius=0.15 - 0.5 * 8.0 / 127.0, seed=7)
    rho = np.repeat([0.0, 0.35, 0.7, 1.0], 6)
    phi = np.tile(2 * np.pi * (np.arange(6) + 0.5) / 6, 4)
    points = np.stack([rho * np.cos(phi), rho * np.sin(phi), np.zeros_like(rho)], 1).astype(np.float32)
    normals = np.tile(np.float32([0, 0, 1]), (len(points), 1))
    e = cache.query(points, normals)
    # The cache holds the estimate at voxel centres: compare there.
    info = cache.info
    size = info["voxel_size"]
    origin = np.float64([-L, -L, 0.0])  # voxel (0,0,0) is centred on the bbox minimum
    centres = origin + np.floor((points - origin) / size + 0.5) * size
    d2 = centres[:, 0] ** 2 + centres[:, 1] ** 2 + r * r
    expected = watts * (r / np.sqrt(d2)) / (4 * math.pi * d2)
    rel = np.abs(e / expected[:, None] - 1.0)
    print(f"worst relative error {rel.max():.4f} (tolerance 0.03)")
    assert e.shape == (24, 3) and e.dtype == np.float32
    assert rel.max() < 0.03, rel.max()
    # The back side of the plane sees no light.
    assert np.all(cache.query(points, -normals) == 0.0)


def closed_box(albedo, emission=(0, 0, 0), inward=False):
    """The unit cube [0,1]^3, all six faces; front faces outward (as photon_physics_test.cpp's
    closedBox) or inward (an emitting furnace)."""
    p = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
    faces = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [0, 4, 7, 3], [1, 2, 6, 5]]
    if inward:
        faces = [f[::-1] for f in faces]
    v, t = quad_mesh([p[i] for f in faces for i in f])
    return v, t, [{"name": "wall", "albedo": (albedo,) * 3, "emission": tuple(emission)}]


def wall_samples(n):
    """n x n points on each of the six faces and the inward normals, (6 n^2, 3) float32."""
    pts, nrm = [], []
    u = (np.arange(n) + 0.5) / n
    a, b = np.meshgrid(u, u, indexing="ij")
    for axis in range(3):
        for plane in (0.0, 1.0):
            p = np.zeros((n * n, 3))
            p[:, axis] = plane
            p[:, (axis + 1) % 3] = a.ravel()
            p[:, (axis + 2) % 3] = b.ravel()
            q = np.zeros((n * n, 3))
            q[:, axis] = 1.0 if plane == 0.0 else -1.0
            pts.append(p)
            nrm.append(q)
    return np.concatenate(pts).astype(np.float32), np.concatenate(nrm).astype(np.float32)


def test_closed_black_box_absorbs_the_emitted_power():
    # ClosedBlackBoxAbsorbsEmittedPower: albedo 0, every photon absorbed at its first hit, so the
    # irradiance integrated over the walls (200 x 200 lookups per face, one query of 240000
    # points) is the emitted power. 4e5 photons, resolution 96. Tolerance 1 %.
    watts = 30.0
    v, t, m = closed_box(0.0)
    scene = vdb_bake.Scene.from_arrays(
        v, t, materials=m, point_lights=[{"position": (0.5, 0.43, 0.57), "power": (watts,) * 3}],
        name="box")
    cache = vdb_bake.bake(scene, photons=400_000, resolution=96, seed=7)
    p, n = wall_samples(200)
    e = cache.query(p, n)
    integral = e.mean(axis=1).sum() / (200 * 200)  # each face has area 1
    print(f"integral {integral:.4f} W, emitted {watts} W")
    assert abs(integral - watts) < 0.01 * watts


def test_furnace_radiance_is_emission_over_one_minus_albedo():
    # A closed box emitting Le from every wall (inward) with albedo a: the radiance inside is
    # Le / (1 - a) everywhere, so every wall receives E = pi Le / (1 - a). 1e6 photons
    # (Russian roulette makes ~1/(1 - a) = 2.5 hits each), 200 x 200 lookups per face in one
    # query: the mean over all walls and the mean of each face within 1 % (the photon noise of
    # a face's total is ~0.3 %: ~4e5 hits; single lookups scatter by a few % around it).
    le, a = 2.0, 0.6
    v, t, m = closed_box(a, emission=(le, le, le), inward=True)
    scene = vdb_bake.Scene.from_arrays(v, t, materials=m, name="furnace")
    cache = vdb_bake.bake(scene, photons=1_000_000, resolution=48, seed=7)
    expected = math.pi * le / (1 - a)
    p, n = wall_samples(200)
    e = cache.query(p, n).mean(axis=1)
    faces = e.reshape(6, -1).mean(axis=1)
    print(f"mean E {e.mean():.4f} W/m^2, expected {expected:.4f}; faces {np.round(faces / expected - 1, 4)}")
    assert abs(e.mean() / expected - 1) < 0.01
    assert np.all(np.abs(faces / expected - 1) < 0.01)
