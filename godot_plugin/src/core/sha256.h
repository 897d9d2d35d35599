// SHA-256 (FIPS 180-4) of a byte string, as lowercase hex. Used to tie an exported policy to the
// arena model it was trained on.
#pragma once

#include <string>

namespace aip {

std::string sha256_hex(const std::string& p_bytes);

}  // namespace aip
