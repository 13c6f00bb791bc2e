/* The .nvdb lookup written against PNanoVDB.h, compiled as C: the port a GLSL or HLSL shader
 * writer makes of export/nanovdb_lookup.h (docs/CACHE_FORMAT.md, "NanoVDB export"), with the
 * same calls a shader has (PNanoVDB's buffer reads, read accessors, blind metadata). The test
 * (nanovdb_test.cpp) checks it against CacheQuery::lookup like the C++ header. */
#define PNANOVDB_C
#include <nanovdb/PNanoVDB.h>

#include "pnanovdb_lookup.h"

static int nameIs(pnanovdb_buf_t buf, pnanovdb_grid_handle_t g, const char* name) {
    /* the grid name: 256 bytes from offset 40, read as words as a shader would */
    for (pnanovdb_uint32_t i = 0; i < 64u; ++i) {
        const pnanovdb_uint32_t w = pnanovdb_grid_get_grid_name(buf, g, i);
        for (pnanovdb_uint32_t b = 0; b < 4u; ++b) {
            const char c = (char)((w >> (8u * b)) & 0xffu);
            if (c != *name) return 0;
            if (c == '\0') return 1;
            ++name;
        }
    }
    return 0;
}

static void layerName(char* out, const char* base, pnanovdb_uint32_t k) {
    char digits[10];
    int n = 0;
    while (*base) *out++ = *base++;
    if (k > 0u) {
        *out++ = '_';
        for (; k > 0u; k /= 10u) digits[n++] = (char)('0' + k % 10u);
        while (n > 0) *out++ = digits[--n];
    }
    *out = '\0';
}

static pnanovdb_uint64_t findGrid(pnanovdb_buf_t buf, pnanovdb_uint64_t size, const char* name) {
    pnanovdb_uint64_t at = 0;
    while (at < size) {
        pnanovdb_grid_handle_t g;
        g.address.byte_offset = at;
        if (nameIs(buf, g, name)) return at;
        at += pnanovdb_grid_get_grid_size(buf, g);
    }
    return ~(pnanovdb_uint64_t)0;
}

/* The address of blind data entry @p i of grid @p g: the metadata entry's address plus its byte
 * offset (relative to the entry, as NanoVDB writes it). */
static pnanovdb_address_t blindData(pnanovdb_buf_t buf, pnanovdb_grid_handle_t g,
                                    pnanovdb_uint32_t i) {
    pnanovdb_gridblindmetadata_handle_t m = pnanovdb_grid_get_gridblindmetadata(buf, g, i);
    return pnanovdb_address_offset64(
        m.address, pnanovdb_int64_as_uint64(pnanovdb_gridblindmetadata_get_byte_offset(buf, m)));
}

int vdb_bake_pnano_bind(const void* data, uint64_t size, VdbBakePnano* out) {
    pnanovdb_buf_t buf = pnanovdb_make_buf((uint32_t*)data, size / 4u);
    char name[64];
    out->data = data;
    out->count = findGrid(buf, size, "cluster_count");
    out->pieces = findGrid(buf, size, "cluster_pieces");
    if (out->count == ~(pnanovdb_uint64_t)0 || out->pieces == ~(pnanovdb_uint64_t)0) return 1;
    pnanovdb_grid_handle_t cg;
    cg.address.byte_offset = out->count;
    const pnanovdb_address_t params = blindData(buf, cg, 0u); /* vdb_bake_lookup */
    out->layers = pnanovdb_read_uint32(buf, pnanovdb_address_offset(params, 4u));
    out->matchCosine = pnanovdb_read_float(buf, pnanovdb_address_offset(params, 8u));
    out->sideNudge = pnanovdb_read_float(buf, pnanovdb_address_offset(params, 12u));
    out->normalScale = pnanovdb_read_float(buf, pnanovdb_address_offset(params, 16u));
    if (out->layers > VDB_BAKE_PNANO_MAX_LAYERS) return 2;
    for (uint32_t k = 0; k < out->layers; ++k) {
        static const char* const bases[3] = {"normal", "irradiance", "irradiance_back"};
        for (int j = 0; j < 3; ++j) {
            layerName(name, bases[j], k);
            out->layer[3u * k + (uint32_t)j] = findGrid(buf, size, name);
            if (out->layer[3u * k + (uint32_t)j] == ~(pnanovdb_uint64_t)0) return 1;
        }
    }
    return 0;
}

static pnanovdb_readaccessor_t accessor(pnanovdb_buf_t buf, pnanovdb_uint64_t grid) {
    pnanovdb_grid_handle_t g;
    g.address.byte_offset = grid;
    pnanovdb_readaccessor_t acc;
    pnanovdb_readaccessor_init(&acc, pnanovdb_tree_get_root(buf, pnanovdb_grid_get_tree(buf, g)));
    return acc;
}

static int floorInt(float x) {
    const int i = (int)x;
    return i - (x < (float)i);
}

static float quantize(float x, float scale) {
    const float c = (x < -1.f ? -1.f : (x > 1.f ? 1.f : x)) * scale;
    int i = (int)c;
    const float f = c - (float)i;
    if (f >= 0.5f) ++i;
    if (f <= -0.5f) --i;
    return (float)i;
}

static uint32_t popcount(uint32_t v) {
    uint32_t n = 0;
    for (; v; v &= v - 1u) ++n;
    return n;
}

void vdb_bake_pnano_lookup(const VdbBakePnano* c, const float p[3], const float n[3],
                           float out[3]) {
    pnanovdb_buf_t buf = pnanovdb_make_buf((uint32_t*)c->data, 0);
    pnanovdb_grid_handle_t cg;
    cg.address.byte_offset = c->count;
    const pnanovdb_map_handle_t map = pnanovdb_grid_get_map(buf, cg);
    pnanovdb_readaccessor_t acc = accessor(buf, c->count);
    out[0] = out[1] = out[2] = 0.f;
    float x[3];
    pnanovdb_coord_t v;
    for (pnanovdb_uint32_t a = 0; a < 3u; ++a)
        x[a] = (p[a] - pnanovdb_map_get_vecf(buf, map, a)) * pnanovdb_map_get_invmatf(buf, map, 4u * a) +
               0.5f;
    v.x = floorInt(x[0] + c->sideNudge * n[0]);
    v.y = floorInt(x[1] + c->sideNudge * n[1]);
    v.z = floorInt(x[2] + c->sideNudge * n[2]);
    if (!pnanovdb_readaccessor_is_active(PNANOVDB_GRID_TYPE_FLOAT, buf, &acc, &v)) {
        v.x = floorInt(x[0]);
        v.y = floorInt(x[1]);
        v.z = floorInt(x[2]);
        if (!pnanovdb_readaccessor_is_active(PNANOVDB_GRID_TYPE_FLOAT, buf, &acc, &v)) return;
    }
    const uint32_t count = (uint32_t)pnanovdb_read_float(
        buf, pnanovdb_readaccessor_get_value_address(PNANOVDB_GRID_TYPE_FLOAT, buf, &acc, &v));
    float bestCos = c->matchCosine * c->normalScale;
    int best = -1, side = 0;
    for (uint32_t k = 0; k < count; ++k) {
        pnanovdb_readaccessor_t a = accessor(buf, c->layer[3u * k]);
        const pnanovdb_address_t q =
            pnanovdb_readaccessor_get_value_address(PNANOVDB_GRID_TYPE_VEC3F, buf, &a, &v);
        const float q0 = quantize(pnanovdb_read_float(buf, q), c->normalScale);
        const float q1 = quantize(pnanovdb_read_float(buf, pnanovdb_address_offset(q, 4u)), c->normalScale);
        const float q2 = quantize(pnanovdb_read_float(buf, pnanovdb_address_offset(q, 8u)), c->normalScale);
        const float cosine = q0 * n[0] + q1 * n[1] + q2 * n[2];
        const float abs = cosine < 0.f ? -cosine : cosine;
        if (abs > bestCos) {
            bestCos = abs;
            best = (int)k;
            side = cosine > 0.f ? 0 : 1;
        }
    }
    if (best < 0) return;
    int layer = best;
    pnanovdb_readaccessor_t pa = accessor(buf, c->pieces);
    if (pnanovdb_readaccessor_is_active(PNANOVDB_GRID_TYPE_INT32, buf, &pa, &v)) {
        pnanovdb_grid_handle_t pg;
        pg.address.byte_offset = c->pieces;
        const pnanovdb_address_t groups = blindData(buf, pg, 0u);
        const pnanovdb_address_t planes = blindData(buf, pg, 1u);
        const pnanovdb_address_t masks = blindData(buf, pg, 2u);
        uint32_t g = (uint32_t)pnanovdb_read_int32(
            buf, pnanovdb_readaccessor_get_value_address(PNANOVDB_GRID_TYPE_INT32, buf, &pa, &v));
        for (;; ++g) {
            const pnanovdb_address_t r = pnanovdb_address_offset(groups, 32u * g);
            const uint32_t rLayer = pnanovdb_read_uint32(buf, r);
            if (rLayer == (uint32_t)best) {
                const uint32_t rCount = pnanovdb_read_uint32(buf, pnanovdb_address_offset(r, 4u));
                const uint32_t planeBegin = pnanovdb_read_uint32(buf, pnanovdb_address_offset(r, 8u));
                const uint32_t planeCount = pnanovdb_read_uint32(buf, pnanovdb_address_offset(r, 12u));
                const uint32_t maskBegin = pnanovdb_read_uint32(buf, pnanovdb_address_offset(r, 16u));
                uint32_t m = 0, bestBits = 64;
                for (uint32_t k = 0; k < planeCount; ++k) {
                    const pnanovdb_address_t s = pnanovdb_address_offset(planes, 16u * (planeBegin + k));
                    const float d = pnanovdb_read_float(buf, s) * p[0] +
                                    pnanovdb_read_float(buf, pnanovdb_address_offset(s, 4u)) * p[1] +
                                    pnanovdb_read_float(buf, pnanovdb_address_offset(s, 8u)) * p[2];
                    if (d > pnanovdb_read_float(buf, pnanovdb_address_offset(s, 12u))) m |= 1u << k;
                }
                for (uint32_t i = 0; i < rCount; ++i) {
                    const uint32_t bits = popcount(
                        pnanovdb_read_uint32(buf, pnanovdb_address_offset(masks, 4u * (maskBegin + i))) ^ m);
                    if (bits < bestBits) {
                        layer = best + (int)i;
                        bestBits = bits;
                    }
                }
                break;
            }
            if (pnanovdb_read_uint32(buf, pnanovdb_address_offset(r, 20u))) break;
        }
    }
    pnanovdb_readaccessor_t ea = accessor(buf, c->layer[3u * (uint32_t)layer + 1u + (uint32_t)side]);
    const pnanovdb_address_t e =
        pnanovdb_readaccessor_get_value_address(PNANOVDB_GRID_TYPE_VEC3F, buf, &ea, &v);
    out[0] = pnanovdb_read_float(buf, e);
    out[1] = pnanovdb_read_float(buf, pnanovdb_address_offset(e, 4u));
    out[2] = pnanovdb_read_float(buf, pnanovdb_address_offset(e, 8u));
}
