// Unit tests of hec.session: parsing, validation messages, round trips, units, result JSON.

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

import hec.session;

using namespace hec;

namespace {

std::string minimal(const std::string& frames_json = R"([
  {"index": 0, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]}, "camera_T_target": {"q": [1, 0, 0, 0], "t": [0, 0, 500]}},
  {"index": 1, "base_T_hand": {"q": [0.7071067811865476, 0.7071067811865476, 0, 0], "t": [10, -20.5, 3]}, "camera_T_target": null}
])",
                    const std::string& unit = "mm") {
  return R"({"format": "hec-session", "version": 1, "length_unit": ")" + unit +
         R"(", "setup": "eye-in-hand", "frames": )" + frames_json + "}";
}

/// The message of the SessionError thrown by parse_session, or "" when it parses.
std::string error_of(const std::string& text) {
  try {
    parse_session(text);
  } catch (const SessionError& e) {
    return e.what();
  }
  return "";
}

std::string frame0(const std::string& base_T_hand) {
  return minimal(R"([{"index": 0, "base_T_hand": )" + base_T_hand + "}]");
}

}  // namespace

TEST_CASE("a minimal session parses with the documented meaning") {
  const Session s = parse_session(minimal());
  CHECK(s.length_unit == "mm");
  CHECK(s.setup == Setup::eye_in_hand);
  REQUIRE(s.frames.size() == 2);
  CHECK(s.frames[1].index == 1);
  CHECK(s.frames[1].base_T_hand->t.y() == -20.5);
  CHECK(s.frames[0].camera_T_target.has_value());
  CHECK_FALSE(s.frames[1].camera_T_target.has_value());
  // Scalar first: (cos 45, sin 45, 0, 0) is 90 degrees about x, mapping y to z.
  const auto y = s.frames[1].base_T_hand->q.rotate({0, 1, 0});
  CHECK(std::abs(y.z() - 1.0) < 1e-12);
  const auto obs = observations(s);
  REQUIRE(obs.size() == 2);
  CHECK(obs[0].camera_T_target->t.z() == 500);
}

TEST_CASE("the documented example document parses, and its optional parts survive a round trip") {
  const std::string doc = R"({
  "format": "hec-session", "version": 1, "length_unit": "mm", "setup": "eye-in-hand",
  "robot":  { "model": "AESOP 3000" },
  "camera": { "width": 640, "height": 480, "K": [600, 0, 320, 0, 601, 240, 0, 0, 1], "distortion": [0.1, -0.2, 0, 0, 0.01] },
  "target": { "type": "chessboard", "cols": 9, "rows": 6, "square": 23.6 },
  "recorder": { "host": "lab-3" },
  "frames": [
    { "index": 7, "time": 0.25, "base_T_hand": { "q": [1, 0, 0, 0], "t": [0.1, 0.2, 0.30000000000000004] },
      "camera_T_target": { "q": [1, 0, 0, 0], "t": [0, 0, 500] },
      "joints": [0, 0.5, 0, 0, 0, 0, 0], "image": "frames/000000.png", "exposure_ms": 8 }
  ],
  "ground_truth": { "hand_T_camera": { "q": [1, 0, 0, 0], "t": [0, 0, 1] } }
})";
  const Session s = parse_session(doc);
  REQUIRE(s.camera);
  CHECK(s.camera->K[4] == 601);
  CHECK(s.camera->distortion.size() == 5);
  REQUIRE(s.target);
  CHECK(s.target->cols == 9);
  CHECK(s.target->square == 23.6);
  CHECK(s.robot_model.value_or("") == "AESOP 3000");
  CHECK(s.frames[0].time.value_or(0) == 0.25);
  CHECK(s.frames[0].joints->size() == 7);
  CHECK(s.frames[0].image.value_or("") == "frames/000000.png");
  REQUIRE(s.ground_truth);
  CHECK(s.ground_truth->X.t.z() == 1);

  const std::string text = to_json(s);
  const Session r = parse_session(text);
  CHECK(to_json(r) == text);                                     // stable
  CHECK(r.frames[0].base_T_hand->t.z() == 0.30000000000000004);  // full precision
  CHECK(r.camera->distortion[1] == -0.2);
  // Unknown fields are kept, at the top level and in frames.
  CHECK(text.find("\"recorder\"") != std::string::npos);
  CHECK(text.find("\"exposure_ms\": 8") != std::string::npos);
}

TEST_CASE("quaternions are normalised on reading") {
  const Session s = parse_session(frame0(R"({"q": [1.05, 0, 0, 0], "t": [0, 0, 0]})"));
  CHECK(std::abs(s.frames[0].base_T_hand->q.norm() - 1) < 1e-15);
}

TEST_CASE("writing and reading again is a fixed point, also for quaternions a little off unit") {
  // Found by fuzz_session (tests/fuzz/corpus/session/regression-renormalised-quaternion.json):
  // normalising an already normalised quaternion again moved its last bits.
  for (const char* q : {"[0.6516960895575988, 0.16058393784515035, 0.1124734195473932, -0.7327037161477993]",
                        "[0.65169616285, 0.16058395590, 0.11247343219, -0.73270379]", "[1.05, 0.01, -0.02, 0.03]"}) {
    const Session s = parse_session(frame0(std::string(R"({"q": )") + q + R"(, "t": [1, 2, 3]})"));
    const std::string once = to_json(s);
    const std::string twice = to_json(parse_session(once));
    CHECK_MESSAGE(once == twice, q);
    const Quat r = parse_session(once).frames[0].base_T_hand->q;
    CHECK(std::abs(r.norm() - 1.0) < 1e-15);
  }
}

TEST_CASE("malformed sessions: one line naming the field and frame, or the byte offset") {
  CHECK(error_of("").find("empty input") != std::string::npos);
  CHECK(error_of("   \n").find("empty input") != std::string::npos);
  CHECK(error_of("hello").find("invalid JSON at byte") != std::string::npos);
  const std::string full = minimal();
  CHECK(error_of(full.substr(0, full.size() / 2)).find("invalid JSON at byte") != std::string::npos);
  CHECK(error_of(std::string(100000, '[')).find("nesting deeper than 64 levels at byte 64") != std::string::npos);
  CHECK(error_of("[1, 2]").find("expected a JSON object") != std::string::npos);
  CHECK(error_of(R"({"format": "x", "version": 1})") == "format: expected \"hec-session\", got \"x\"");
  CHECK(error_of(R"({"format": "hec-session", "version": 2})").find("version: unsupported version 2") == 0);
  CHECK(error_of(R"({"format": "hec-session", "version": "1"})") == "version: expected an integer, got a string");
  CHECK(error_of(minimal("[]", "inch")).find("length_unit: unknown length unit \"inch\"") == 0);
  CHECK(error_of(R"({"format": "hec-session", "version": 1, "length_unit": "m", "setup": "eye-in-hand"})") ==
        "frames: missing");
  CHECK(error_of(minimal("[]")) == "frames: empty (a session needs at least one frame)");
  CHECK(error_of(minimal("{}")) == "frames: expected an array, got an object");
  const std::string overflow = frame0(R"({"q": [1, 0, 0, 0], "t": [0, 1e999, 0]})");
  CHECK(error_of(overflow) == "frames[0].base_T_hand.t[1]: non-finite number 1e999");
  CHECK(error_of(minimal(R"([{"index": 0, "time": -1e500, "base_T_hand": {"q": [1,0,0,0], "t": [0,0,0]}}])")) ==
        "frames[0].time: non-finite number -1e500");
  CHECK(error_of(R"({"a": [[1, 2], [3, 1e400]]})") == "a[1][1]: non-finite number 1e400");
  CHECK(error_of("{\"a\": 1, \"b\": ") ==
        "invalid JSON at byte 14: syntax error while parsing value - unexpected end of input; "
        "expected '[', '{', or a literal");
  CHECK(error_of(frame0(R"({"q": [1, 0, 0, 0], "t": ["0", 0, 0]})")) ==
        "frames[0].base_T_hand.t[0]: expected a number, got a string");
  CHECK(error_of(frame0(R"({"q": [1, 0, 0, 0], "t": [0, 0]})")) ==
        "frames[0].base_T_hand.t: expected 3 numbers, got 2");
  CHECK(error_of(frame0(R"({"q": [1, 0, 0], "t": [0, 0, 0]})")) ==
        "frames[0].base_T_hand.q: expected 4 numbers, got 3");
  CHECK(error_of(frame0(R"({"q": [0, 0, 0, 0], "t": [0, 0, 0]})")) ==
        "frames[0].base_T_hand.q: quaternion norm 0 outside [0.9, 1.1]");
  CHECK(error_of(frame0(R"({"q": [2, 0, 0, 0], "t": [0, 0, 0]})")) ==
        "frames[0].base_T_hand.q: quaternion norm 2 outside [0.9, 1.1]");
  CHECK(error_of(frame0(R"({"t": [0, 0, 0]})")) == "frames[0].base_T_hand.q: missing");
  CHECK(error_of(minimal(R"([{"index": 0}])")) == "frames[0].base_T_hand: missing");
  CHECK(error_of(minimal(R"([{"index": 0.5, "base_T_hand": {"q": [1,0,0,0], "t": [0,0,0]}}])")) ==
        "frames[0].index: expected an integer, got 0.5");
  const std::string p = R"({"q": [1, 0, 0, 0], "t": [0, 0, 0]})";
  CHECK(error_of(minimal(R"([{"index": 4, "base_T_hand": )" + p + R"(}, {"index": 5, "base_T_hand": )" + p +
                         R"(}, {"index": 4, "base_T_hand": )" + p + "}]")) ==
        "frames[2].index: duplicate frame index 4 (also in frames[0])");
  CHECK(error_of(minimal(R"([{"index": 0, "base_T_hand": )" + p +
                         R"(, "camera_T_target": {"q": [1,0,0,0], "t": [0,0,"x"]}}])")) ==
        "frames[0].camera_T_target.t[2]: expected a number, got a string");
  CHECK(error_of(minimal(R"([{"index": 0, "base_T_hand": )" + p + R"(, "joints": [0, true]}])")) ==
        "frames[0].joints[1]: expected a number, got a boolean");
  std::string with_truth = minimal();
  with_truth.insert(with_truth.size() - 1, R"(, "ground_truth": {"base_T_camera": {"q": [1,0,0,0], "t": [0,0,0]}})");
  CHECK(error_of(with_truth) == "ground_truth.base_T_camera: given for an eye-in-hand session, expected hand_T_camera");
}

TEST_CASE("changing the length unit scales every length and nothing else") {
  const Session mm = parse_session(minimal());
  const Session m = with_length_unit(mm, "m");
  CHECK(m.length_unit == "m");
  CHECK(m.frames[1].base_T_hand->t.x() == doctest::Approx(0.010).epsilon(1e-15));
  CHECK(m.frames[0].camera_T_target->t.z() == doctest::Approx(0.5).epsilon(1e-15));
  CHECK(m.frames[1].base_T_hand->q == mm.frames[1].base_T_hand->q);
  const Session back = with_length_unit(m, "mm");
  CHECK(back.frames[1].base_T_hand->t.y() == doctest::Approx(-20.5).epsilon(1e-15));
  CHECK_THROWS_AS(with_length_unit(mm, "km"), SessionError);
  CHECK(metres_per_unit("mm") == 0.001);
}

TEST_CASE("result JSON holds the documented fields at full precision and reads back") {
  CalibrationResult r;
  r.setup = Setup::eye_to_hand;
  r.X = Pose{Quat{0.5, 0.5, 0.5, 0.5}, {0.1 + 0.2, -1.0 / 3.0, 1e-17}};
  r.Y = Pose{Quat::identity(), {1, 2, 3}};
  r.frames_used = {0, 1, 2, 4};
  r.frames_rejected = {3};
  r.motions_selected = 12;
  r.motions_inlier = 10;
  r.condition_number = 23.5;
  r.frame_errors.push_back({});
  const std::string text = result_to_json(r, "m");
  CHECK(text.find("\"base_T_camera\"") != std::string::npos);
  CHECK(text.find("\"hand_T_target\"") != std::string::npos);
  CHECK(text.find("\"frames_used\": 4") != std::string::npos);
  CHECK(text.find("\"condition_number\": 23.5") != std::string::npos);
  CHECK(text.find("\"motions_inlier\": 10") != std::string::npos);
  const ResultTransforms back = parse_result(text);
  CHECK(back.setup == Setup::eye_to_hand);
  CHECK(back.length_unit == "m");
  CHECK(back.X.t.x() == 0.1 + 0.2);  // exact: the text round-trips the double
  CHECK(back.X.t.y() == -1.0 / 3.0);
  REQUIRE(back.Y);
  CHECK(back.Y->t.z() == 3);
  CalibrationOptions o;
  o.method = Method::temporal;
  CHECK(result_to_json(r, "m", o).find("\"method\": \"temporal\"") != std::string::npos);
  CHECK_THROWS_AS(parse_result(R"({"length_unit": "m"})"), SessionError);
}

TEST_CASE("mutated and truncated sessions throw SessionError and nothing else") {
  const std::string base = to_json(parse_session(minimal()));
  const std::string alphabet = "{}[]\",:0123456789.-eE truenullfalse\\";
  unsigned state = 12345;
  const auto next = [&state] {
    state = state * 1103515245u + 12345u;
    return (state >> 8) & 0xffffffu;
  };
  int rejected = 0;
  for (int i = 0; i < 3000; ++i) {
    std::string text = base;
    const unsigned kind = next() % 3;
    if (kind == 0) {
      text.resize(next() % text.size());
    } else {
      for (unsigned k = 0, n = 1 + next() % 3; k < n; ++k) {
        const std::size_t at = next() % text.size();
        if (kind == 1)
          text[at] = alphabet[next() % alphabet.size()];
        else
          text.erase(at, 1 + next() % 8);
      }
    }
    try {
      parse_session(text);
    } catch (const SessionError& e) {
      ++rejected;
      const std::string msg = e.what();
      CHECK(!msg.empty());
      CHECK(msg.find('\n') == std::string::npos);
    } catch (const std::exception& e) {
      FAIL("not a SessionError: ", e.what(), " for ", text);
    }
  }
  CHECK(rejected > 2000);
}

TEST_CASE("detected image points (corners): kept through a round trip, checked against the target") {
  // A 3 x 2 chessboard has 6 points; an AprilTag 4.
  auto with_target = [](const std::string& target, const std::string& corners) {
    return R"({"format": "hec-session", "version": 1, "length_unit": "mm", "setup": "eye-in-hand", "target": )" +
           target + R"(, "frames": [{"index": 7, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]}, "corners": )" +
           corners + "}]}";
  };
  const std::string board = R"({"type": "chessboard", "cols": 3, "rows": 2, "square": 10})";
  const std::string six = "[[1.5, 2], [3, 4.25], [5, 6], [7, 8], [9, 10], [11, 12.125]]";
  const Session s = parse_session(with_target(board, six));
  REQUIRE(s.frames[0].corners.size() == 6);
  CHECK(s.frames[0].corners[1][1] == 4.25);
  CHECK(s.frames[0].corners[5][1] == 12.125);
  CHECK(s.frames[0].extra.empty());  // a known field, not an extra
  const Session again = parse_session(to_json(s));
  CHECK((again.frames[0].corners == s.frames[0].corners));
  CHECK(target_point_count(*s.target) == 6);
  CHECK(parse_session(with_target(R"({"type": "apriltag", "square": 50})", "[[0, 0], [1, 0], [1, 1], [0, 1]]"))
            .frames[0]
            .corners.size() == 4);
  // Frames without corners stay as they were.
  CHECK(parse_session(minimal()).frames[0].corners.empty());

  CHECK(error_of(with_target(board, "[[1, 2], [3, 4]]")) == "frames[0].corners: holds 2 points, the chessboard has 6");
  CHECK(error_of(with_target(board, "[[1, 2], [3, 4], [5], [7, 8], [9, 10], [11, 12]]")) ==
        "frames[0].corners[2]: expected 2 numbers, got 1");
  CHECK(error_of(with_target(board, "[[1, 2], [3, 4], [5, 1e999], [7, 8], [9, 10], [11, 12]]")) ==
        "frames[0].corners[2][1]: non-finite number 1e999");
  CHECK(error_of(with_target(board, R"("none")")) ==
        "frames[0].corners: expected an array of [u, v] image points, got a string");
  CHECK(error_of(with_target(R"({"type": "ring_grid", "cols": 3, "rows": 2, "square": 10})", six)) ==
        "frames[0].corners: image points of a target of type \"ring_grid\", whose points hec does not know");
  // A circle grid: symmetric dot k at ((k % cols), (k / cols)) * spacing; asymmetric in OpenCV's layout.
  const std::string grid = R"({"type": "circles", "cols": 3, "rows": 2, "spacing": 10})";
  const Session c = parse_session(with_target(grid, six));
  CHECK(target_points(*c.target)[4].x() == 10);
  CHECK(target_points(*c.target)[4].y() == 10);
  const Session a = parse_session(
      with_target(R"({"type": "circles", "cols": 3, "rows": 2, "spacing": 10, "asymmetric": true})", six));
  CHECK(target_points(*a.target)[4].x() == 30);  // (2 * 1 + 1 % 2) * 10
  CHECK(parse_session(to_json(a)).target->asymmetric);
  CHECK(parse_session(to_json(c)).target->spacing == 10);
  CHECK(
      error_of(with_target(R"({"type": "circles", "cols": 3, "rows": 3, "spacing": 10})", six)) ==
      "target.marked_origin: a square symmetric grid needs its origin marked (its numbering is otherwise ambiguous by "
      "quarter turns)");
  CHECK(error_of(with_target(R"({"type": "circles", "cols": 3, "rows": 2, "spacing": 10, "asymmetric": 1})", six)) ==
        "target.asymmetric: expected true or false, got a number");
  CHECK(error_of(minimal(R"([{"index": 0, "base_T_hand": {"q": [1,0,0,0], "t": [0,0,0]}, "corners": [[1, 2]]}])")) ==
        "frames[0].corners: image points without a target (the session needs \"target\" to say which points they are)");
}

TEST_CASE("ChArUco targets and partial views (corner_ids): read, written, checked") {
  auto with = [](const std::string& target, const std::string& frame_fields) {
    return R"({"format": "hec-session", "version": 1, "length_unit": "m", "setup": "eye-to-hand", "target": )" +
           target + R"(, "frames": [{"index": 3, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]}, )" + frame_fields +
           "}]}";
  };
  const std::string board =
      R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04, "marker": 0.02, "dictionary": "DICT_6X6_250"})";
  const std::string three = R"("corners": [[1, 2], [3, 4], [5, 6]], "corner_ids": [0, 5, 23])";
  const Session s = parse_session(with(board, three));
  REQUIRE(s.target);
  CHECK(s.target->squares_x == 5);
  CHECK(s.target->squares_y == 7);
  CHECK(s.target->marker == 0.02);
  CHECK(s.target->dictionary == "DICT_6X6_250");
  // OpenCV's numbering: (squares_x - 1) * (squares_y - 1) inner corners, k at ((k % 4) + 1, (k / 4) + 1) squares.
  CHECK(target_point_count(*s.target) == 24);
  const auto points = target_points(*s.target);
  CHECK(points[5].x() == doctest::Approx(0.08));
  CHECK(points[5].y() == doctest::Approx(0.08));
  CHECK(points[23].x() == doctest::Approx(0.16));
  CHECK(points[23].y() == doctest::Approx(0.24));
  CHECK((s.frames[0].corner_ids == std::vector<int>{0, 5, 23}));
  CHECK(s.frames[0].extra.empty());
  const Session again = parse_session(to_json(s));
  CHECK((again.frames[0].corner_ids == s.frames[0].corner_ids));
  CHECK(again.target->dictionary == "DICT_6X6_250");
  CHECK(again.target->marker == 0.02);

  CHECK(error_of(with(board, R"("corners": [[1, 2], [3, 4]], "corner_ids": [0, 0])")) ==
        "frames[0].corner_ids[1]: point 0 appears twice");
  CHECK(error_of(with(board, R"("corners": [[1, 2], [3, 4]], "corner_ids": [0, 24])")) ==
        "frames[0].corner_ids[1]: 24 is not a point of the charuco (0 to 23)");
  CHECK(error_of(with(board, R"("corners": [[1, 2], [3, 4]], "corner_ids": [0])")) ==
        "frames[0].corner_ids: holds 1 numbers for 2 corners");
  CHECK(error_of(with(board, R"("corners": [[1, 2], [3, 4]])")) ==
        "frames[0].corners: holds 2 points, the charuco has 24 (a partial view needs corner_ids)");
  CHECK(error_of(with(board, R"("corners": [[1, 2]], "corner_ids": "all")")) ==
        "frames[0].corner_ids: expected an array of target point numbers, got a string");
  auto board_with = [&](const std::string& field, const std::string& value) {
    std::string b = board;
    const auto at = b.find("\"" + field + "\": ");
    const auto end = b.find_first_of(",}", at);
    return b.substr(0, at) + "\"" + field + "\": " + value + b.substr(end);
  };
  CHECK(error_of(with(board_with("dictionary", R"("DICT_9X9_1")"), three)) ==
        "target.dictionary: \"DICT_9X9_1\" is not an OpenCV ArUco dictionary (e.g. DICT_6X6_250)");
  CHECK(error_of(with(board_with("marker", "0.04"), three)) ==
        "target.marker: must be positive and smaller than the square");
  CHECK(error_of(with(board_with("squares_x", "2"), three)) == "target.squares_x: must be 3 to 100");
}

TEST_CASE("the criterion a request gets: the image criterion when the session has its inputs, else a note") {
  using Kind = CriterionRequest::Kind;
  Session s = parse_session(
      R"({"format": "hec-session", "version": 1, "length_unit": "mm", "setup": "eye-in-hand",
          "camera": {"width": 640, "height": 480, "K": [500, 0, 320, 0, 510, 240, 0, 0, 1], "distortion": [0.1, -0.2, 0, 0, 0.05]},
          "target": {"type": "chessboard", "cols": 3, "rows": 2, "square": 10},
          "frames": [{"index": 0, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]},
                      "corners": [[1, 2], [3, 4], [5, 6], [7, 8], [9, 10], [11, 12]]},
                     {"index": 1, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 1]}}]})");
  std::string note = "stale";
  CHECK_FALSE(choose_criterion(s, {Kind::pose, std::nullopt, true}, note, "x"));
  CHECK(note.empty());

  const auto ic = choose_criterion(s, {Kind::automatic, PoseAccuracy{0.05, 0.2}, true}, note, "x");
  REQUIRE(ic);
  CHECK(note.empty());
  CHECK(ic->fx == 500);
  CHECK(ic->fy == 510);
  CHECK(ic->cy == 240);
  CHECK(ic->distortion[4] == 0.05);
  REQUIRE(ic->corners.size() == 2);  // one entry per frame, empty without corners
  CHECK(ic->corners[0].size() == 6);
  CHECK(ic->corners[1].empty());
  REQUIRE(ic->robot_accuracy);
  CHECK(ic->robot_accuracy->translation == 0.2);
  CHECK(ic->refine_intrinsics);
  // The target's points in the corners' order: row by row, x along a row.
  REQUIRE(ic->target_points.size() == 6);
  CHECK(ic->target_points[2].x() == 20);
  CHECK(ic->target_points[3].x() == 0);
  CHECK(ic->target_points[3].y() == 10);

  s.camera.reset();
  CHECK_FALSE(choose_criterion(s, {Kind::automatic, std::nullopt, false}, note, "x"));
  CHECK(note.empty());  // auto falls back silently
  CHECK_FALSE(choose_criterion(s, {Kind::image, std::nullopt, false}, note, "--criterion image"));
  CHECK(note ==
        "--criterion image asks for the image criterion, but the session has no camera intrinsics: the pose "
        "criterion is used");
  CHECK_FALSE(choose_criterion(s, {Kind::automatic, std::nullopt, true}, note, "--refine-intrinsics"));
  CHECK(note.rfind("--refine-intrinsics asks for the image criterion", 0) == 0);
  for (auto& f : s.frames) f.corners.clear();
  CHECK_FALSE(choose_criterion(s, {Kind::image, std::nullopt, false}, note, "y"));
  CHECK(note.find("no frame has corners") != std::string::npos);
}

TEST_CASE("camera.distortion: OpenCV's 4, 5, 8 (rational), 12 or 14 coefficients; the image criterion takes 8") {
  const auto with_distortion = [](const std::string& d) {
    return R"({"format": "hec-session", "version": 1, "length_unit": "mm", "setup": "eye-in-hand",
          "camera": {"width": 640, "height": 480, "K": [500, 0, 320, 0, 510, 240, 0, 0, 1], "distortion": )" +
           d + R"(},
          "target": {"type": "chessboard", "cols": 3, "rows": 2, "square": 10},
          "frames": [{"index": 0, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]},
                      "corners": [[1, 2], [3, 4], [5, 6], [7, 8], [9, 10], [11, 12]]}]})";
  };
  for (const char* d : {"[]", "[0.1, 0, 0, 0]", "[0.1, 0, 0, 0, 0]", "[0.1, 0, 0, 0, 0, 0.2, 0, 0]",
                        "[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]", "[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]"}) {
    CAPTURE(d);
    CHECK(error_of(with_distortion(d)).empty());
  }
  for (const char* d : {"[0.1]", "[0.1, 0, 0, 0, 0, 0]", "[0.1, 0, 0, 0, 0, 0, 0]", "[0, 0, 0, 0, 0, 0, 0, 0, 0]"}) {
    CAPTURE(d);
    const std::string e = error_of(with_distortion(d));
    CHECK(e.find("camera.distortion") != std::string::npos);
    CHECK(e.find("OpenCV's model has 4 or 5") != std::string::npos);
  }
  using Kind = CriterionRequest::Kind;
  std::string note;
  // Eight: the rational model, its k4 k5 k6 kept (and refined with the intrinsics).
  const auto rational =
      choose_criterion(parse_session(with_distortion("[0.1, -0.2, 0.001, 0.002, 0.05, 0.3, 0.02, 0.004]")),
                       {Kind::image, std::nullopt, true}, note, "x");
  REQUIRE(rational);
  CHECK(rational->rational_distortion);
  CHECK(rational->distortion[4] == 0.05);
  CHECK(rational->distortion[5] == 0.3);
  CHECK(rational->distortion[7] == 0.004);
  const auto five = choose_criterion(parse_session(with_distortion("[0.1, -0.2, 0, 0, 0.05]")),
                                     {Kind::image, std::nullopt, true}, note, "x");
  REQUIRE(five);
  CHECK_FALSE(five->rational_distortion);
  CHECK(five->distortion[5] == 0);
  // A thin-prism term is beyond the model: the pose criterion, and why.
  CHECK_FALSE(choose_criterion(parse_session(with_distortion("[0.1, 0, 0, 0, 0, 0, 0, 0, 0.01, 0, 0, 0]")),
                               {Kind::image, std::nullopt, false}, note, "--criterion image"));
  CHECK(note.find("beyond the rational model's k1 k2 p1 p2 k3 k4 k5 k6") != std::string::npos);
}

TEST_CASE("an AprilGrid target: Kalibr's layout and numbering, partial views, checked fields, a round trip") {
  const auto with_target = [](const std::string& t, const std::string& frame_points) {
    return R"({"format": "hec-session", "version": 1, "length_unit": "m", "setup": "eye-in-hand", "target": )" + t +
           R"(, "frames": [{"index": 0, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]})" + frame_points + "}]}";
  };
  const std::string grid =
      R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 6, "tag": 0.088, "spacing": 0.3, "family": "tag36h11"})";
  const Session s = parse_session(with_target(grid, R"(, "corners": [[1, 2], [3, 4], [5, 6], [7, 8], [9, 10], [11, 12]],
                                                        "corner_ids": [0, 1, 12, 13, 143, 142])"));
  REQUIRE(s.target);
  CHECK(s.target->tags_x == 6);
  CHECK(s.target->square == 0.088);
  CHECK(s.target->tag_spacing == 0.3);
  const auto p = target_points(*s.target);
  REQUIRE(p.size() == 144);  // Kalibr's 6 x 6 grid: 4 corners a tag
  // Tag 0's corners: 0 and 1 along the bottom, 12 and 13 above them (rows of 12 corners).
  CHECK(p[1].x() == doctest::Approx(0.088));
  CHECK(p[12].y() == doctest::Approx(0.088));
  CHECK(p[13].x() == doctest::Approx(0.088));
  // Corner 2, the next tag's bottom left, one tag and one gap (0.3 x 0.088) along x.
  CHECK(p[2].x() == doctest::Approx(0.088 * 1.3));
  // The last corner, tag 35's top right: 5 pitches and a tag each way.
  CHECK(p[143].x() == doctest::Approx(5 * 0.088 * 1.3 + 0.088));
  CHECK(p[143].y() == doctest::Approx(5 * 0.088 * 1.3 + 0.088));
  const Session again = parse_session(to_json(s));
  REQUIRE(again.target);
  CHECK(again.target->type == "aprilgrid");
  CHECK(again.target->family == "tag36h11");
  CHECK(again.target->tag_spacing == 0.3);
  CHECK(again.frames[0].corner_ids == s.frames[0].corner_ids);
  // In millimetres the tag scales, the spacing (a ratio) does not.
  const Session mm = with_length_unit(s, "mm");
  CHECK(mm.target->square == doctest::Approx(88));
  CHECK(mm.target->tag_spacing == 0.3);
  for (const auto& [t, says] : std::vector<std::pair<std::string, std::string>>{
           {R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 6, "tag": 0.088, "spacing": 0.3})", "target.family"},
           {R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 6, "tag": 0.088, "spacing": 0.3, "family": "t36h11"})",
            "not an AprilTag family"},
           {R"({"type": "aprilgrid", "tags_x": 0, "tags_y": 6, "tag": 0.088, "spacing": 0.3, "family": "tag36h11"})",
            "target.tags_x"},
           {R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 6, "tag": -1, "spacing": 0.3, "family": "tag36h11"})",
            "target.tag"},
           {R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 6, "tag": 0.088, "spacing": 0, "family": "tag36h11"})",
            "target.spacing"}}) {
    CAPTURE(t);
    CHECK(error_of(with_target(t, "")).find(says) != std::string::npos);
  }
  // A partial view needs corner_ids; with them, each a corner of the grid.
  CHECK(error_of(with_target(grid, R"(, "corners": [[1, 2], [3, 4]])")).find("a partial view needs corner_ids") !=
        std::string::npos);
  CHECK(error_of(with_target(grid, R"(, "corners": [[1, 2]], "corner_ids": [144])")).find("0 to 143") !=
        std::string::npos);
}

TEST_CASE("the guidance keeps in view a whole chessboard or circle grid, and enough of a coded board") {
  const auto session_with = [](const std::string& target) {
    return parse_session(
        R"({"format": "hec-session", "version": 1, "length_unit": "m", "setup": "eye-in-hand", "target": )" + target +
        R"(, "camera": {"width": 640, "height": 480, "K": [600, 0, 320, 0, 600, 240, 0, 0, 1], "distortion": []},
            "frames": [{"index": 0, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 0, 0]}}]})");
  };
  const auto inside = [](const auto& outline, const auto& p, double margin) {
    return p.x() >= outline[0].x() + margin && p.x() <= outline[2].x() - margin && p.y() >= outline[0].y() + margin &&
           p.y() <= outline[2].y() - margin;
  };
  struct Case {
    std::string target;
    double margin;           // how far inside the outline every point must lie (whole targets)
    std::size_t min_points;  // how many points the outline must hold (0: all of them)
  };
  for (const Case& c : std::vector<Case>{
           {R"({"type": "chessboard", "cols": 9, "rows": 6, "square": 0.025})", 0.05, 0},
           {R"({"type": "circles", "cols": 4, "rows": 11, "spacing": 0.02, "asymmetric": true})", 0.02, 0},
           {R"({"type": "circles", "cols": 10, "rows": 10, "spacing": 0.03, "marked_origin": true})", 0.03, 0},
           {R"({"type": "charuco", "squares_x": 12, "squares_y": 9, "square": 0.03, "marker": 0.022,
                "dictionary": "DICT_5X5_250"})",
            0, 9},
           {R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 6, "tag": 0.088, "spacing": 0.3, "family": "tag36h11"})", 0,
            16}}) {
    CAPTURE(c.target);
    const Session s = session_with(c.target);
    const GuidanceOptions g = guidance_defaults(s);
    REQUIRE(g.camera);
    REQUIRE(g.target_outline.size() == 4);
    const auto points = target_points(*s.target);
    const Vector3<double> centre = target_centre(*s.target);
    CHECK((g.target_point - centre).norm() < 1e-12);
    std::size_t held = 0;
    for (const auto& p : points) held += inside(g.target_outline, p, c.margin * (1 - 1e-9)) ? 1 : 0;
    if (c.min_points == 0) {
      CHECK(held == points.size());
    } else {
      // A window about the centre that holds enough points and lies on the board, not the whole board.
      CHECK(held >= c.min_points);
      CHECK(held < points.size() / 2);
      CHECK(inside(g.target_outline, centre, 0));
      // Never beyond the board's edge (within one square of its outer corners).
      double lo = 1e9, hi = -1e9;
      for (const auto& p : points) lo = std::min({lo, p.x(), p.y()}), hi = std::max({hi, p.x(), p.y()});
      CHECK(std::min(g.target_outline[0].x(), g.target_outline[0].y()) >= lo - 0.03 - 1e-12);
      CHECK(std::max(g.target_outline[2].x(), g.target_outline[2].y()) <= hi + 0.03 + 1e-12);
    }
  }
  // A single tag has no outline: only its centre is kept in view.
  const GuidanceOptions tag = guidance_defaults(session_with(R"({"type": "apriltag", "square": 0.05})"));
  CHECK(tag.target_outline.empty());
}
