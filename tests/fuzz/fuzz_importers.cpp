// Fuzz targets for the importers of native/importers.hpp (one executable per format, chosen by
// HEC_FUZZ_FORMAT at compile time; 6 is the `--target` text of hec record and hec import). The input is cut at NUL
// bytes into the files the importer reads (written to a private scratch folder). Only hec::cli::Failure may leave an
// importer, and every session it returns must pass through the session writer and reader.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "fuzz_input.hpp"
#include "importers.hpp"
import hec;
import hec.session;

namespace {
namespace fs = std::filesystem;

hec::Session run(const std::vector<std::string>& parts, const hec::cli::ImportOptions& o) {
  const fs::path& dir = hec::fuzz::scratch_dir();
#if HEC_FUZZ_FORMAT == 1  // visp: pose_fPe_N.yaml / pose_cPo_N.yaml, N = 1, 2
  const fs::path folder = dir / "visp";
  fs::remove_all(folder);
  fs::create_directories(folder);
  static const char* names[] = {"pose_fPe_1.yaml", "pose_cPo_1.yaml", "pose_fPe_2.yaml", "pose_cPo_2.yaml"};
  for (std::size_t i = 0; i < parts.size() && i < 4; ++i) hec::fuzz::write_file(folder / names[i], parts[i]);
  return hec::cli::import_visp(folder.string(), o);
#elif HEC_FUZZ_FORMAT == 2  // moveit: one pose_samples.json
  hec::fuzz::write_file(dir / "pose_samples.json", parts[0]);
  return hec::cli::import_moveit((dir / "pose_samples.json").string(), o);
#elif HEC_FUZZ_FORMAT == 5  // camera_info: a ROS camera_info YAML or an OpenCV FileStorage file
  hec::fuzz::write_file(dir / "camera.yaml", parts[0]);
  hec::Session s;
  s.frames.push_back({});
  s.frames[0].base_T_hand = hec::Pose::identity();
  s.camera = hec::cli::read_camera_info((dir / "camera.yaml").string());
  (void)o;
  return s;
#elif HEC_FUZZ_FORMAT == 6  // target: `--target` text[, NUL, a file's body for "@FILE"[, NUL, the unit as a byte]]
  const bool from_file = parts.size() > 1 && !parts[1].empty();
  if (from_file) hec::fuzz::write_file(dir / "target.json", parts[1]);
  const std::string unit = parts.size() > 2 && !parts[2].empty() && (parts[2][0] & 1) ? "m" : "mm";
  hec::Session s;
  s.length_unit = unit;
  s.frames.push_back({});
  s.frames[0].base_T_hand = hec::Pose::identity();
  s.target = hec::cli::target_description(from_file ? "@" + (dir / "target.json").string() : parts[0], unit);
  if (hec::target_point_count(*s.target) == 0) __builtin_trap();  // a target it accepts has points
  (void)o;
  return s;
#else  // csv (3) and tum (4): hand file, NUL, camera file[, NUL, the rotation convention and pairing as two bytes]
  const fs::path hand = dir / "hand.txt", camera = dir / "camera.txt";
  hec::fuzz::write_file(hand, parts[0]);
  hec::fuzz::write_file(camera, parts.size() > 1 ? parts[1] : std::string());
  hec::cli::ImportOptions with = o;
  if (parts.size() > 2 && !parts[2].empty()) {
    std::vector<hec::RotationConvention> all{{hec::RotationConvention::Kind::quat_xyzw},
                                             {hec::RotationConvention::Kind::quat_wxyz},
                                             {hec::RotationConvention::Kind::rotation_vector},
                                             {hec::RotationConvention::Kind::matrix}};
    for (bool degrees : {true, false})
      for (const auto& c : hec::euler_conventions(degrees)) all.push_back(c);
    const auto pick = static_cast<unsigned char>(parts[2][0]);
    with.robot_rotation = all[pick % all.size()];
    with.camera_rotation = all[(pick / 7) % all.size()];
    if (parts[2].size() > 1) {
      const auto p = static_cast<unsigned char>(parts[2][1]);
      with.pairing = p % 3 == 0   ? hec::cli::Pairing::stream
                     : p % 3 == 1 ? hec::cli::Pairing::nearest
                                  : hec::cli::Pairing::index;
      with.pairing_given = (p & 4) != 0;
      with.robot_unit = (p & 8) ? "mm" : "in";
    }
  }
#if HEC_FUZZ_FORMAT == 3
  return hec::cli::import_csv(hand.string(), camera.string(), with);
#else
  return hec::cli::import_tum(hand.string(), camera.string(), with);
#endif
#endif
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<std::string> parts = hec::fuzz::split_parts(hec::fuzz::as_text(data, size), 4);
  hec::cli::ImportOptions o;
  o.output_path = (hec::fuzz::scratch_dir() / "session.json").string();
  try {
    const hec::Session s = run(parts, o);
    (void)hec::parse_session(hec::to_json(s));  // an imported session is a valid session
  } catch (const hec::cli::Failure&) {
  }
  return 0;
}
