// Structural check of a .vdb file before OpenVDB reads it.
//
// OpenVDB's reader trusts every length and offset in a file. On a truncated file a read past the
// end leaves a length variable uninitialised, so the next std::string or buffer is allocated with
// whatever was on the stack: runs were seen allocating (and touching) 12-15 GB and being OOM-killed
// on a 5 kB truncated cache, depending on the stack contents. This check walks the parts
// io::File::open reads (header, file metadata, grid descriptors with their byte ranges) with
// every length bounded by the bytes that remain, and throws a one-line InputError instead.
#pragma once

#include <string>

namespace vdb_bake {

/// Throws InputError "PATH: not a readable VDB file (WHY)" when the file is not a VDB file, is
/// truncated, or holds a length or grid byte range beyond its end. Files of an unknown (newer)
/// format version are left to OpenVDB.
void checkVdbFileStructure(const std::string& path);

}  // namespace vdb_bake
