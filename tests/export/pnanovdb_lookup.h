/* The PNanoVDB (C) port of the .nvdb lookup, for the test: pnanovdb_lookup.c. */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define VDB_BAKE_PNANO_MAX_LAYERS 64

/* Byte offsets of the grids in one buffer holding every grid of the file back to back. */
typedef struct VdbBakePnano {
    const void* data; /* 32-byte aligned */
    uint64_t count, pieces;
    uint64_t layer[3 * VDB_BAKE_PNANO_MAX_LAYERS]; /* normal_k, irradiance_k, irradiance_back_k */
    uint32_t layers;
    float matchCosine, sideNudge, normalScale;
} VdbBakePnano;

/* 0 when bound; 1 a grid is missing; 2 too many layers. @p size in bytes. */
int vdb_bake_pnano_bind(const void* data, uint64_t size, VdbBakePnano* out);
/* Irradiance (W/m^2) at world-space p on the side unit n points to. */
void vdb_bake_pnano_lookup(const VdbBakePnano* c, const float p[3], const float n[3], float out[3]);

#ifdef __cplusplus
}
#endif
