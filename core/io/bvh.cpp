#include "core/io/bvh.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <system_error>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/io/file_bytes.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;

constexpr std::array<BvhChannel, 6> kAllChannels = {BvhChannel::Xposition, BvhChannel::Yposition,
                                                    BvhChannel::Zposition, BvhChannel::Xrotation,
                                                    BvhChannel::Yrotation, BvhChannel::Zrotation};

/// A token quoted for a one-line message: at most 32 characters, unprintables as '?'.
std::string shown(std::string_view token) {
  std::string s(token.substr(0, 32));
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  }
  return "'" + s + (token.size() > 32 ? "...'" : "'");
}

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

std::string_view trimmed(std::string_view s) {
  while (!s.empty() && isBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && isBlank(s.back())) s.remove_suffix(1);
  return s;
}

void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isBlank(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !isBlank(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
}

enum class Number { Ok, NotANumber, NotFinite };

/// The whole token as a finite double (a leading '+' is allowed).
Number parseReal(std::string_view tok, double& v) {
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (end != tok.data() + tok.size()) return Number::NotANumber;
  if (ec == std::errc::result_out_of_range) return Number::NotFinite;
  if (ec != std::errc()) return Number::NotANumber;
  return std::isfinite(v) ? Number::Ok : Number::NotFinite;
}

/// The whole token as an integer (a leading '+' is allowed); false if it is not one or overflows.
bool parseInteger(std::string_view tok, long long& v) {
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && end == tok.data() + tok.size();
}

std::optional<BvhChannel> channelFromName(std::string_view name) {
  for (BvhChannel c : kAllChannels) {
    if (bvhChannelName(c) == name) return c;
  }
  return std::nullopt;
}


class Parser {
 public:
  Parser(std::string_view text, const std::string& source, const BvhReadOptions& options)
      : text_(text), source_(source), options_(options) {
    if (text_.starts_with("\xEF\xBB\xBF")) pos_ = 3;  // UTF-8 byte-order mark
  }

  BvhMotion run() {
    readHierarchy();
    readMotion();
    return std::move(motion_);
  }

 private:
  /// An open ROOT, JOINT or End Site block and what it still needs.
  struct Block {
    int joint;       ///< the joint, or for an End Site the joint it belongs to
    bool endSite;    ///< an End Site block
    long long line;  ///< line of its keyword
    int stage;       ///< 0: needs OFFSET, 1: needs CHANNELS, 2: complete (children may follow)
  };

  [[noreturn]] void fail(long long line, const std::string& problem) const {
    throw Error(source_ + ":" + std::to_string(line) + ": " + problem);
  }

  /// The line at which the end of the text is reported.
  long long lastLine() const { return line_ > 0 ? line_ : 1; }

  /// Next line without its line end; false at the end of the text.
  bool nextLine(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    std::size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    pos_ = end < text_.size() ? end + 1 : end;
    ++line_;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
  }

  /// Next line that is not blank, split into tokens; false at the end of the text.
  bool nextStatement() {
    while (nextLine(current_)) {
      split(current_, tok_);
      if (!tok_.empty()) return true;
    }
    return false;
  }

  std::string describe(const Block& b) const {
    const BvhJoint& j = motion_.joints[b.joint];
    return b.endSite
               ? "the End Site of joint '" + messageText(j.name) + "' (line " +
                     std::to_string(b.line) + ")"
               : "joint '" + messageText(j.name) + "' (line " + std::to_string(b.line) + ")";
  }

  /// The name after ROOT or JOINT: the rest of the line, trimmed.
  std::string jointName() {
    std::string_view rest = trimmed(current_);
    rest.remove_prefix(tok_[0].size());
    rest = trimmed(rest);
    if (rest.empty()) fail(line_, std::string(tok_[0]) + " needs a name");
    if (rest.find_first_of("{}") != std::string_view::npos) {
      fail(line_, "joint name " + shown(rest) + " contains a brace; put '{' and '}' on lines of " +
                      "their own");
    }
    const std::string name(rest);
    if (const int other = motion_.jointIndex(name); other >= 0) {
      fail(line_, "duplicate joint name " + shown(name) + " (first at line " +
                      std::to_string(motion_.joints[other].line) + "); joint names must be unique");
    }
    return name;
  }

  /// After ROOT, JOINT or End Site on line `declared`: the next statement must be '{'.
  void expectOpeningBrace(const std::string& what, long long declared) {
    if (!nextStatement()) {
      fail(lastLine(), "the file ends after " + what + " (line " + std::to_string(declared) +
                           "); expected '{'; the file is truncated");
    }
    if (tok_.size() != 1 || tok_[0] != "{") {
      fail(line_, "expected '{' after " + what + " (line " + std::to_string(declared) +
                      "), found " + shown(trimmed(current_)));
    }
  }

  void addJoint(int parent) {
    BvhJoint j;
    j.name = jointName();
    j.parent = parent;
    j.line = line_;
    motion_.joints.push_back(std::move(j));
    const int index = static_cast<int>(motion_.joints.size()) - 1;
    const long long declared = line_;
    expectOpeningBrace(
        std::string(parent < 0 ? "ROOT" : "JOINT") + " '" +
            messageText(motion_.joints.back().name) + "'",
        declared);
    stack_.push_back(Block{index, false, declared, 0});
  }

  /// Fails unless the open block is complete (has its OFFSET and, for a joint, its CHANNELS);
  /// `what` is the statement found.
  void requireComplete(const Block& b, const std::string& what) const {
    if (b.stage == 0) fail(line_, describe(b) + " has no OFFSET: expected OFFSET, found " + what);
    if (b.stage == 1 && !b.endSite) {
      fail(line_, describe(b) + " has no CHANNELS line: expected CHANNELS, found " + what);
    }
  }

  Eigen::Vector3d readOffset() {
    if (tok_.size() != 4) {
      fail(line_, "OFFSET needs 3 numbers, found " + std::to_string(tok_.size() - 1));
    }
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
      const Number n = parseReal(tok_[1 + k], v[k]);
      if (n == Number::NotANumber)
        fail(line_, "cannot read " + shown(tok_[1 + k]) + " as a number");
      if (n == Number::NotFinite) {
        fail(line_, "OFFSET value " + shown(tok_[1 + k]) + " is not a finite number");
      }
    }
    return v;
  }

  void readChannels(BvhJoint& joint) {
    long long n = 0;
    if (tok_.size() < 2 || !parseInteger(tok_[1], n)) {
      fail(line_, "CHANNELS needs a channel count (3 or 6) followed by the channel names");
    }
    if (n != 3 && n != 6) fail(line_, "channel count must be 3 or 6, found " + std::to_string(n));
    if (static_cast<long long>(tok_.size()) != 2 + n) {
      fail(line_, "CHANNELS " + std::to_string(n) + " lists " + std::to_string(tok_.size() - 2) +
                      " channel names");
    }
    if (channelTotal_ > std::numeric_limits<int>::max() - 6) {
      fail(line_, "too many channels in the hierarchy");
    }
    joint.firstChannel = channelTotal_;
    for (std::size_t i = 2; i < tok_.size(); ++i) {
      const std::optional<BvhChannel> c = channelFromName(tok_[i]);
      if (!c) {
        fail(line_, "unknown channel " + shown(tok_[i]) +
                        "; expected Xposition, Yposition, Zposition, Xrotation, Yrotation or "
                        "Zrotation");
      }
      for (BvhChannel earlier : joint.channels) {
        if (earlier == *c) fail(line_, "channel " + shown(tok_[i]) + " is listed twice");
      }
      joint.channels.push_back(*c);
    }
    channelTotal_ += static_cast<int>(n);
  }

  void readHierarchy() {
    if (!nextStatement()) fail(lastLine(), "the file is empty; a BVH file starts with HIERARCHY");
    if (tok_.size() != 1 || tok_[0] != "HIERARCHY") {
      fail(line_,
           "expected HIERARCHY at the start of a BVH file, found " + shown(trimmed(current_)));
    }
    if (!nextStatement()) fail(lastLine(), "the file ends after HIERARCHY; expected ROOT <name>");
    if (tok_[0] != "ROOT") fail(line_, "expected ROOT <name>, found " + shown(trimmed(current_)));
    addJoint(-1);

    std::vector<long long> endSiteLine(1, 0);
    while (!stack_.empty()) {
      Block& top = stack_.back();
      if (!nextStatement()) {
        fail(lastLine(),
             "the file ends inside " + describe(top) + "; it is truncated or a '}' is missing");
      }
      const std::string_view kw = tok_[0];
      const std::string found = shown(trimmed(current_));
      BvhJoint& joint = motion_.joints[top.joint];
      if (kw == "OFFSET") {
        if (top.stage != 0) fail(line_, describe(top) + " already has its OFFSET");
        (top.endSite ? joint.endSite : joint.offset) = readOffset();
        top.stage = top.endSite ? 2 : 1;
      } else if (kw == "CHANNELS") {
        if (top.endSite) fail(line_, "an End Site has no CHANNELS (" + describe(top) + ")");
        if (top.stage == 0) fail(line_, describe(top) + " has no OFFSET before its CHANNELS");
        if (top.stage == 2) fail(line_, describe(top) + " already has its CHANNELS");
        readChannels(joint);
        top.stage = 2;
      } else if (kw == "JOINT") {
        requireComplete(top, found);
        if (top.endSite) fail(line_, "an End Site cannot contain joints (" + describe(top) + ")");
        addJoint(top.joint);
        endSiteLine.push_back(0);
      } else if (kw == "End" && tok_.size() == 2 && tok_[1] == "Site") {
        requireComplete(top, found);
        if (top.endSite) fail(line_, "an End Site cannot contain another (" + describe(top) + ")");
        if (joint.hasEndSite) {
          fail(line_, "joint '" + messageText(joint.name) +
                          "' has a second End Site (first at line " +
                          std::to_string(endSiteLine[top.joint]) + ")");
        }
        const long long declared = line_;
        const int owner = top.joint;  // `top` and `joint` may dangle once the stack grows
        expectOpeningBrace("End Site", declared);
        motion_.joints[owner].hasEndSite = true;
        endSiteLine[owner] = declared;
        stack_.push_back(Block{owner, true, declared, 0});
      } else if (kw == "}" && tok_.size() == 1) {
        requireComplete(top, found);
        if (!top.endSite) rootClosedLine_ = line_;
        stack_.pop_back();
      } else if (kw == "{" && tok_.size() == 1) {
        fail(line_, "unexpected '{' in " + describe(top) + "; '{' only follows ROOT, JOINT or " +
                        "End Site");
      } else if (kw == "ROOT") {
        fail(line_, "ROOT inside " + describe(top) + "; a file has one ROOT, children are JOINT");
      } else if (kw == "MOTION" || kw == "HIERARCHY" || kw == "Frames:" || kw == "Frame") {
        fail(line_, found + " inside " + describe(top) + "; a '}' is missing");
      } else {
        fail(line_, "unknown keyword " + shown(kw) + " in " + describe(top));
      }
    }

    // The ROOT block is closed: MOTION must follow.
    if (!nextStatement()) {
      fail(lastLine(), "MOTION section missing: the file ends after the hierarchy");
    }
    const std::string_view kw = tok_[0];
    if (kw == "MOTION" && tok_.size() == 1) return;
    const std::string closed =
        " (the ROOT block closed at line " + std::to_string(rootClosedLine_) + "); expected MOTION";
    if (kw == "}" && tok_.size() == 1) fail(line_, "'}' without a matching '{'" + closed);
    if (kw == "ROOT") fail(line_, "a second ROOT; one skeleton per file is supported" + closed);
    if (kw == "JOINT" || kw == "OFFSET" || kw == "CHANNELS" || kw == "{" ||
        (kw == "End" && tok_.size() == 2 && tok_[1] == "Site")) {
      fail(line_, shown(trimmed(current_)) + " outside the hierarchy" + closed);
    }
    if (kw == "Frames:" || kw == "Frame") {
      fail(line_, "MOTION section missing: " + shown(trimmed(current_)) + " before MOTION");
    }
    fail(line_, "unknown keyword " + shown(kw) + closed);
  }

  /// Column `c` of a frame row, for messages: "column 7 (LeftUpLeg Zrotation)".
  std::string describeColumn(int c) const {
    for (const BvhJoint& j : motion_.joints) {
      const int k = c - j.firstChannel;
      if (k >= 0 && k < static_cast<int>(j.channels.size())) {
        return "column " + std::to_string(c + 1) + " (" + messageText(j.name) + " " +
               std::string(bvhChannelName(j.channels[k])) + ")";
      }
    }
    return "column " + std::to_string(c + 1);
  }

  /// Parses the current line as frame row `row` (0-based) into out[0 .. channelTotal_).
  void readRow(long long row, double* out) const {
    std::size_t i = 0, count = 0;
    const std::string_view s = current_;
    while (i < s.size()) {  // count first: a wrong count is the likelier mistake
      while (i < s.size() && isBlank(s[i])) ++i;
      if (i == s.size()) break;
      ++count;
      while (i < s.size() && !isBlank(s[i])) ++i;
    }
    if (count != static_cast<std::size_t>(channelTotal_)) {
      fail(line_, "frame row " + std::to_string(row + 1) + " has " + std::to_string(count) +
                      (count == 1 ? " number" : " numbers") + "; the hierarchy has " +
                      std::to_string(channelTotal_) + " channels");
    }
    i = 0;
    for (int c = 0; c < channelTotal_; ++c) {
      while (isBlank(s[i])) ++i;
      std::size_t j = i;
      while (j < s.size() && !isBlank(s[j])) ++j;
      const std::string_view token = s.substr(i, j - i);
      const Number n = parseReal(token, out[c]);
      if (n != Number::Ok) {
        fail(line_,
             "frame row " + std::to_string(row + 1) + ", " + describeColumn(c) + ": " +
                 (n == Number::NotFinite
                      ? shown(token) + " is not a finite number (NaN, infinite or out of range)"
                      : "cannot read " + shown(token) + " as a number"));
      }
      i = j;
    }
  }

  /// True if the current line is a well-formed frame row.
  bool isRow() const {
    std::vector<double> scratch(static_cast<std::size_t>(channelTotal_));
    try {
      readRow(0, scratch.data());
      return true;
    } catch (const Error&) {
      return false;
    }
  }

  void readMotion() {
    if (!nextStatement()) {
      fail(lastLine(), "the file ends after MOTION; expected 'Frames: <count>'");
    }
    if (tok_[0] != "Frames:" || tok_.size() != 2) {
      fail(line_, "expected 'Frames: <count>' after MOTION, found " + shown(trimmed(current_)));
    }
    long long declared = 0;
    if (!parseInteger(tok_[1], declared) || declared < 1) {
      fail(line_, "'Frames:' needs a positive integer, found " + shown(tok_[1]));
    }
    const long long framesLine = line_;

    if (!nextStatement()) {
      fail(lastLine(), "the file ends after 'Frames:'; expected 'Frame Time: <seconds>'");
    }
    if (tok_.size() != 3 || tok_[0] != "Frame" || tok_[1] != "Time:") {
      fail(line_,
           "expected 'Frame Time: <seconds>' after 'Frames:', found " + shown(trimmed(current_)));
    }
    double frameTime = 0;
    if (parseReal(tok_[2], frameTime) != Number::Ok || !(frameTime > 0)) {
      fail(line_, "'Frame Time:' needs a positive number of seconds, found " + shown(tok_[2]));
    }
    const long long frameTimeLine = line_;

    // Every value takes at least 2 bytes (a digit and a separator or line end), but the last of
    // the file may lack its line end. Checked before allocating the table.
    const auto remaining = static_cast<long long>(text_.size() - pos_);
    const long long perFrame = 2LL * channelTotal_;
    if (declared > (remaining + 1) / perFrame) {
      fail(framesLine, "'Frames: " + std::to_string(declared) +
                           "' cannot be right: " + std::to_string(declared) + " rows of " +
                           std::to_string(channelTotal_) + " numbers need at least 2 bytes per " +
                           "number, but only " + std::to_string(remaining) + " bytes follow line " +
                           std::to_string(frameTimeLine));
    }
    if (declared > std::numeric_limits<int>::max()) {
      fail(framesLine, "more than " + std::to_string(std::numeric_limits<int>::max()) +
                           " frames are not supported");
    }

    motion_.frameTime_s = frameTime;
    motion_.declaredFrames = static_cast<int>(declared);
    motion_.frames.resize(declared, channelTotal_);
    for (long long r = 0; r < declared; ++r) {
      if (!nextStatement()) {
        fail(lastLine(), "the file ends after " + std::to_string(r) + " of the " +
                             std::to_string(declared) + " frame rows declared at line " +
                             std::to_string(framesLine) + "; it is truncated");
      }
      readRow(r, &motion_.frames(r, 0));
    }

    if (!nextStatement()) return;
    if (!options_.keepRowsBeyondFrameCount) {
      if (isRow()) {
        fail(line_, "a frame row beyond the " + std::to_string(declared) + " declared at line " +
                        std::to_string(framesLine) +
                        "; correct 'Frames:' or read with keepRowsBeyondFrameCount");
      }
      fail(line_, "unexpected text after the last frame row: " + shown(trimmed(current_)));
    }
    std::vector<double> extra;
    long long row = declared;
    do {
      if (row >= std::numeric_limits<int>::max()) {
        fail(line_, "more than " + std::to_string(std::numeric_limits<int>::max()) +
                        " frames are not supported");
      }
      extra.resize(extra.size() + static_cast<std::size_t>(channelTotal_));
      readRow(row++, extra.data() + extra.size() - channelTotal_);
    } while (nextStatement());
    const Eigen::Index extraRows = static_cast<Eigen::Index>(extra.size()) / channelTotal_;
    motion_.frames.conservativeResize(declared + extraRows, Eigen::NoChange);
    motion_.frames.bottomRows(extraRows) =
        Eigen::Map<const BvhFrames>(extra.data(), extraRows, channelTotal_);
  }

  std::string_view text_;
  const std::string& source_;
  const BvhReadOptions& options_;
  std::size_t pos_ = 0;
  long long line_ = 0;
  std::string_view current_;           ///< the last line read
  std::vector<std::string_view> tok_;  ///< its tokens (for statements)
  std::vector<Block> stack_;
  int channelTotal_ = 0;
  long long rootClosedLine_ = 0;
  BvhMotion motion_;
};

void checkFrame(const BvhMotion& motion, int frame, const char* function) {
  if (frame < -1 || frame >= motion.frameCount()) {
    throw Error(std::string(function) + ": frame " + std::to_string(frame) + " is outside [-1, " +
                std::to_string(motion.frameCount()) + ")");
  }
}

void checkJoint(const BvhMotion& motion, int joint, const char* function) {
  if (joint < 0 || joint >= static_cast<int>(motion.joints.size())) {
    throw Error(std::string(function) + ": joint " + std::to_string(joint) + " is outside [0, " +
                std::to_string(motion.joints.size()) + ")");
  }
}

/// Right-handed rotation by `degrees` about the axis of a rotation channel.
Eigen::Matrix3d axisRotation(BvhChannel channel, double degrees) {
  // Reduce first, exactly, so large angles keep their accuracy.
  const double a = std::remainder(degrees, 360.0) * (std::numbers::pi / 180.0);
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  switch (channel) {
    case BvhChannel::Xrotation:
      r << 1, 0, 0, 0, c, -s, 0, s, c;
      break;
    case BvhChannel::Yrotation:
      r << c, 0, s, 0, 1, 0, -s, 0, c;
      break;
    case BvhChannel::Zrotation:
      r << c, -s, 0, s, c, 0, 0, 0, 1;
      break;
    default:
      r.setIdentity();
  }
  return r;
}

Eigen::Matrix3d localRotationUnchecked(const BvhMotion& motion, int frame, int joint) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (frame < 0) return r;
  const BvhJoint& j = motion.joints[joint];
  for (std::size_t k = 0; k < j.channels.size(); ++k) {
    if (isRotation(j.channels[k])) {
      r = r *
          axisRotation(j.channels[k], motion.frames(frame, j.firstChannel + static_cast<int>(k)));
    }
  }
  return r;
}

Eigen::Vector3d localTranslationUnchecked(const BvhMotion& motion, int frame, int joint) {
  const BvhJoint& j = motion.joints[joint];
  Eigen::Vector3d t = j.offset;
  if (frame < 0) return t;
  for (std::size_t k = 0; k < j.channels.size(); ++k) {
    const double v = motion.frames(frame, j.firstChannel + static_cast<int>(k));
    switch (j.channels[k]) {
      case BvhChannel::Xposition:
        t.x() += v;
        break;
      case BvhChannel::Yposition:
        t.y() += v;
        break;
      case BvhChannel::Zposition:
        t.z() += v;
        break;
      default:
        break;
    }
  }
  return t;
}

}  // namespace

std::string_view bvhChannelName(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::Xposition:
      return "Xposition";
    case BvhChannel::Yposition:
      return "Yposition";
    case BvhChannel::Zposition:
      return "Zposition";
    case BvhChannel::Xrotation:
      return "Xrotation";
    case BvhChannel::Yrotation:
      return "Yrotation";
    case BvhChannel::Zrotation:
      return "Zrotation";
  }
  return "?";
}

bool isRotation(BvhChannel channel) {
  return channel == BvhChannel::Xrotation || channel == BvhChannel::Yrotation ||
         channel == BvhChannel::Zrotation;
}

int BvhJoint::column(BvhChannel channel) const {
  for (std::size_t k = 0; k < channels.size(); ++k) {
    if (channels[k] == channel) return firstChannel + static_cast<int>(k);
  }
  return -1;
}

int BvhMotion::jointIndex(std::string_view name) const {
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == name) return static_cast<int>(j);
  }
  return -1;
}

std::vector<int> BvhMotion::children(int joint) const {
  std::vector<int> out;
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].parent == joint) out.push_back(static_cast<int>(j));
  }
  return out;
}

BvhMotion parseBvh(std::string_view text, const std::string& source,
                   const BvhReadOptions& options) {
  return Parser(text, source, options).run();
}

BvhMotion readBvh(const std::string& path, const BvhReadOptions& options) {
  const std::string text = readFileBytes(path, "a .bvh motion file");
  return parseBvh(text, path, options);
}

Eigen::Matrix3d localRotation(const BvhMotion& motion, int frame, int joint) {
  checkFrame(motion, frame, "localRotation");
  checkJoint(motion, joint, "localRotation");
  return localRotationUnchecked(motion, frame, joint);
}

Eigen::Vector3d localTranslation(const BvhMotion& motion, int frame, int joint) {
  checkFrame(motion, frame, "localTranslation");
  checkJoint(motion, joint, "localTranslation");
  return localTranslationUnchecked(motion, frame, joint);
}

Eigen::Vector3d rootTranslation(const BvhMotion& motion, int frame) {
  checkFrame(motion, frame, "rootTranslation");
  checkJoint(motion, 0, "rootTranslation");
  return localTranslationUnchecked(motion, frame, 0);
}

BvhPose forwardKinematics(const BvhMotion& motion, int frame) {
  checkFrame(motion, frame, "forwardKinematics");
  const auto n = static_cast<Eigen::Index>(motion.joints.size());
  BvhPose pose;
  pose.positions.resize(n, 3);
  pose.endSites.resize(n, 3);
  pose.rotations.resize(motion.joints.size());
  for (Eigen::Index j = 0; j < n; ++j) {
    const int ji = static_cast<int>(j);
    const BvhJoint& joint = motion.joints[j];
    const Eigen::Matrix3d r = localRotationUnchecked(motion, frame, ji);
    const Eigen::Vector3d t = localTranslationUnchecked(motion, frame, ji);
    if (joint.parent < 0) {
      pose.rotations[j] = r;
      pose.positions.row(j) = t.transpose();
    } else {
      const Eigen::Matrix3d& g = pose.rotations[joint.parent];
      pose.rotations[j] = g * r;
      pose.positions.row(j) = pose.positions.row(joint.parent) + (g * t).transpose();
    }
    pose.endSites.row(j) = pose.positions.row(j);
    if (joint.hasEndSite) pose.endSites.row(j) += (pose.rotations[j] * joint.endSite).transpose();
  }
  return pose;
}

}  // namespace panoman
