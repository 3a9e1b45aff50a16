// Fuzz target: the AESOP frame decoder (hw/protocol/aesop_codec.hpp, docs/aesop-protocol.md).
// decode_frame on the whole input, and the streaming decoder fed the same bytes in chunks whose
// sizes come from the first byte. Decoding never throws; every decoded message re-encodes to a
// frame that decodes to the same message; the reported offsets stay inside the stream.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <variant>
#include <vector>

#include "hw/protocol/aesop_codec.hpp"

namespace {
void check_roundtrip(const hec::hw::Message& m) {
  const hec::hw::AesopCodec codec;
  const std::vector<std::uint8_t> bytes = codec.encode(m);
  const hec::hw::DecodeEvent again = hec::hw::decode_frame(bytes);
  const auto* back = std::get_if<hec::hw::Message>(&again);
  if (back == nullptr || !(*back == m)) std::abort();
  if (m.type == hec::hw::MessageType::joints || m.type == hec::hw::MessageType::sim_truth_joints)
    if (!hec::hw::decode_joints_payload(m.payload)) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  const hec::hw::DecodeEvent one = hec::hw::decode_frame(bytes);
  if (const auto* m = std::get_if<hec::hw::Message>(&one)) check_roundtrip(*m);

  hec::hw::AesopCodec codec;
  const std::size_t chunk = size > 0 ? std::size_t{1} + data[0] % 16 : 1;
  std::size_t dropped = 0;
  for (std::size_t pos = 0; pos < size; pos += chunk) {
    codec.feed(bytes.subspan(pos, std::min(chunk, size - pos)));
    while (auto e = codec.poll()) {
      if (const auto* m = std::get_if<hec::hw::Message>(&*e)) {
        check_roundtrip(*m);
      } else {
        const auto& err = std::get<hec::hw::DecodeError>(*e);
        if (err.offset + err.bytes > size || err.bytes == 0 || err.reason.empty()) std::abort();
        dropped += err.bytes;
      }
    }
  }
  if (dropped > size) std::abort();
  (void)codec.reset();
  return 0;
}
