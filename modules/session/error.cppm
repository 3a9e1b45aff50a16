// hec.session:error: the error of reading session and result text, shared by the module's units.
module;
#include <stdexcept>
export module hec.session:error;

export namespace hec {

/// Malformed session or result text. The message is one line naming the field and the frame
/// index (`frames[3].base_T_hand.q: ...`) or the byte offset for broken JSON.
class SessionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Deepest nesting of arrays/objects that parse_session and parse_result accept.
inline constexpr int max_json_depth = 64;

}  // namespace hec
