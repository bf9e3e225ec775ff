#include "core/io/bvh.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "tests/support/files.h"

namespace {

using panoman::testfiles::expectError;

namespace fs = std::filesystem;
using panoman::BvhChannel;
using panoman::BvhMotion;
using panoman::BvhPose;
using panoman::BvhReadOptions;
using panoman::Error;
using panoman::forwardKinematics;
using panoman::localRotation;
using panoman::readBvh;

const fs::path kDebianBvh = "/usr/share/assimp/models/BVH";

#define SKIP_WITHOUT_DEBIAN_BVH()                                                      \
  if (!fs::is_directory(kDebianBvh)) {                                                 \
    GTEST_SKIP() << kDebianBvh << " is absent; install the package assimp-testmodels"; \
  }

/// A fresh, empty folder for the running test.
fs::path testDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "bvh" / info->test_suite_name() / info->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

fs::path writeFile(const std::string& name, const std::string& bytes) {
  const fs::path path = testDir() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  EXPECT_TRUE(out.good()) << path;
  return path;
}

// A small valid file; the line numbers are those the error tests refer to.
const std::string kSmall =
    "HIERARCHY\n"                                                                 // 1
    "ROOT Hips\n"                                                                 // 2
    "{\n"                                                                         // 3
    "  OFFSET 0 0 0\n"                                                            // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"  // 5
    "  JOINT Chest\n"                                                             // 6
    "  {\n"                                                                       // 7
    "    OFFSET 0 1 0\n"                                                          // 8
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"                              // 9
    "    End Site\n"                                                              // 10
    "    {\n"                                                                     // 11
    "      OFFSET 0 1 0\n"                                                        // 12
    "    }\n"                                                                     // 13
    "  }\n"                                                                       // 14
    "}\n"                                                                         // 15
    "MOTION\n"                                                                    // 16
    "Frames: 2\n"                                                                 // 17
    "Frame Time: 0.04\n"                                                          // 18
    "0 0 0 0 0 0 0 0 0\n"                                                         // 19
    "1 2 3 0 0 0 0 0 0\n";                                                        // 20

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

/// kSmall with its (1-based) line `n` replaced by `replacement`, or removed if there is none.
std::string smallWithLine(int n, const std::optional<std::string>& replacement) {
  std::vector<std::string> lines = linesOf(kSmall);
  if (replacement) {
    lines.at(n - 1) = *replacement;
  } else {
    lines.erase(lines.begin() + (n - 1));
  }
  return joined(lines);
}

/// kSmall with `text` inserted as line `n` (the old line n and those after it move down).
std::string smallInserting(int n, const std::string& text) {
  std::vector<std::string> lines = linesOf(kSmall);
  lines.insert(lines.begin() + (n - 1), text);
  return joined(lines);
}

/// The first `n` lines of kSmall.
std::string smallUpTo(int n) {
  std::vector<std::string> lines = linesOf(kSmall);
  lines.resize(n);
  return joined(lines);
}

/// Writes `text` to a file, reads it, and expects an Error starting "<path>:<line>: " and
/// containing `problem`.
void expectBvhError(const std::string& text, int line, const std::string& problem,
                    const BvhReadOptions& options = {}) {
  const fs::path path = writeFile("bad.bvh", text);
  const std::string message = expectError([&] { readBvh(path.string(), options); }, {problem});
  const std::string where = path.string() + ":" + std::to_string(line) + ": ";
  EXPECT_EQ(message.rfind(where, 0), 0u) << "expected to start with '" << where << "': " << message;
}

BvhMotion readText(const std::string& text, const BvhReadOptions& options = {}) {
  return readBvh(writeFile("motion.bvh", text).string(), options);
}

// ---------------------------------------------------------------------------------------------
// The Debian files

struct DebianFile {
  std::string name;
  int joints, channels, frames, declaredFrames;
  double frameTime_s;
};

const std::vector<DebianFile> kDebianFiles = {
    {"01_01.bvh", 31, 96, 2752, 2752, 0.0083333},
    {"01_03.bvh", 31, 96, 4511, 4511, 0.0083333},
    // Declares 3069 frames and holds 3070 well-formed rows.
    {"Boxing_Toes.bvh", 21, 66, 3070, 3069, 0.01},
};

const BvhReadOptions kKeepRows{.keepRowsBeyondFrameCount = true};

BvhMotion readDebian(const DebianFile& f) {
  return readBvh((kDebianBvh / f.name).string(), kKeepRows);
}

const std::vector<std::string> kCmuJoints = {
    "Hips",         "LHipJoint",      "LeftUpLeg",    "LeftLeg",         "LeftFoot",
    "LeftToeBase",  "RHipJoint",      "RightUpLeg",   "RightLeg",        "RightFoot",
    "RightToeBase", "LowerBack",      "Spine",        "Spine1",          "Neck",
    "Neck1",        "Head",           "LeftShoulder", "LeftArm",         "LeftForeArm",
    "LeftHand",     "LeftFingerBase", "LFingers",     "LThumb",          "RightShoulder",
    "RightArm",     "RightForeArm",   "RightHand",    "RightFingerBase", "RFingers",
    "RThumb"};
const std::vector<int> kCmuParents = {-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,
                                      0,  11, 12, 13, 14, 15, 13, 17, 18, 19, 20,
                                      21, 20, 13, 24, 25, 26, 27, 28, 27};
const std::vector<std::string> kBoxingJoints = {
    "Hips",         "Ab",         "Chest",     "Neck",        "Head",          "LeftCollar",
    "LeftShoulder", "LeftElbow",  "LeftWrist", "RightCollar", "RightShoulder", "RightElbow",
    "RightWrist",   "LeftHip",    "LeftKnee",  "LeftAnkle",   "LeftToes",      "RightHip",
    "RightKnee",    "RightAnkle", "RightToes"};
const std::vector<int> kBoxingParents = {-1, 0,  1, 2,  3,  2,  5, 6,  7,  2, 9,
                                         10, 11, 0, 13, 14, 15, 0, 17, 18, 19};

TEST(BvhDebian, ThreeFilesParseWithTheirHierarchyCountsAndFrameTimes) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const DebianFile& f : kDebianFiles) {
    SCOPED_TRACE(f.name);
    const BvhMotion m = readDebian(f);
    EXPECT_EQ(static_cast<int>(m.joints.size()), f.joints);
    EXPECT_EQ(m.channelCount(), f.channels);
    EXPECT_EQ(m.frameCount(), f.frames);
    EXPECT_EQ(m.declaredFrames, f.declaredFrames);
    EXPECT_EQ(m.frameTime_s, f.frameTime_s);
    std::vector<std::string> names;
    std::vector<int> parents;
    for (const auto& j : m.joints) {
      names.push_back(j.name);
      parents.push_back(j.parent);
    }
    const bool boxing = f.name == "Boxing_Toes.bvh";
    EXPECT_EQ(names, boxing ? kBoxingJoints : kCmuJoints);
    EXPECT_EQ(parents, boxing ? kBoxingParents : kCmuParents);
    EXPECT_EQ(m.joints[0].channels.size(), 6u);
    for (std::size_t j = 1; j < m.joints.size(); ++j) EXPECT_EQ(m.joints[j].channels.size(), 3u);
  }
}

TEST(BvhDebian, CmuFilesParseWithoutTolerances) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const char* name : {"01_01.bvh", "01_03.bvh"}) {
    SCOPED_TRACE(name);
    const BvhMotion m = readBvh((kDebianBvh / name).string());
    EXPECT_EQ(m.frameCount(), m.declaredFrames);
  }
}

TEST(BvhDebian, BoxingToesExtraRowIsRejectedByDefault) {
  SKIP_WITHOUT_DEBIAN_BVH();
  const std::string path = (kDebianBvh / "Boxing_Toes.bvh").string();
  expectError([&] { readBvh(path); }, {path + ":3199: ", "beyond the 3069 declared at line 128",
                                       "keepRowsBeyondFrameCount"});
}

/// The value after `key` in the file's text, and the numbers on the lines after "Frame Time:",
/// read with the standard library rather than the reader under test.
struct IndependentRead {
  long long declaredFrames = 0;
  std::vector<std::vector<double>> rows;
};

IndependentRead readIndependently(const fs::path& path) {
  IndependentRead out;
  std::istringstream in(slurp(path));
  std::string line;
  bool inRows = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string first;
    if (!(words >> first)) continue;
    if (inRows) {
      std::vector<double> row;
      std::istringstream numbers(line);
      for (double v; numbers >> v;) row.push_back(v);
      out.rows.push_back(row);
    } else if (first == "Frames:") {
      words >> out.declaredFrames;
    } else if (first == "Frame") {
      inRows = true;
    }
  }
  return out;
}

TEST(BvhDebian, FrameCountEqualsTheHeaderAndValuesMatchAnIndependentRead) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const DebianFile& f : kDebianFiles) {
    SCOPED_TRACE(f.name);
    const BvhMotion m = readDebian(f);
    const IndependentRead ref = readIndependently(kDebianBvh / f.name);
    EXPECT_EQ(m.declaredFrames, ref.declaredFrames);
    ASSERT_EQ(m.frameCount(), static_cast<int>(ref.rows.size()));
    if (f.name != "Boxing_Toes.bvh") {
      EXPECT_EQ(m.frameCount(), ref.declaredFrames);
    }
    for (int r = 0; r < m.frameCount(); ++r) {
      ASSERT_EQ(static_cast<int>(ref.rows[r].size()), m.channelCount()) << "row " << r;
      for (int c = 0; c < m.channelCount(); ++c) {
        ASSERT_EQ(m.frames(r, c), ref.rows[r][c]) << "row " << r << " column " << c;
      }
    }
  }
}

TEST(BvhDebian, HierarchyHasParentsFirstAndContiguousChannelColumns) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const DebianFile& f : kDebianFiles) {
    SCOPED_TRACE(f.name);
    const BvhMotion m = readDebian(f);
    ASSERT_FALSE(m.joints.empty());
    EXPECT_EQ(m.joints[0].parent, -1);
    int column = 0;
    std::set<std::string> names;
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
      const auto& joint = m.joints[j];
      if (j > 0) {
        EXPECT_GE(joint.parent, 0) << joint.name;
        EXPECT_LT(joint.parent, static_cast<int>(j)) << joint.name;
      }
      EXPECT_EQ(joint.firstChannel, column) << joint.name;
      column += static_cast<int>(joint.channels.size());
      EXPECT_TRUE(names.insert(joint.name).second) << joint.name;
      EXPECT_EQ(m.jointIndex(joint.name), static_cast<int>(j));
      for (int child : m.children(static_cast<int>(j))) {
        EXPECT_EQ(m.joints[child].parent, static_cast<int>(j));
      }
      for (std::size_t k = 0; k < joint.channels.size(); ++k) {
        EXPECT_EQ(joint.column(joint.channels[k]), joint.firstChannel + static_cast<int>(k));
      }
    }
    EXPECT_EQ(column, m.channelCount());
    EXPECT_EQ(m.jointIndex("NoSuchJoint"), -1);
  }
}

TEST(BvhDebian, BoneLengthsAreConstantAndEqualTheOffsets) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const DebianFile& f : kDebianFiles) {
    SCOPED_TRACE(f.name);
    const BvhMotion m = readDebian(f);
    double worst = 0;
    for (int frame = -1; frame < m.frameCount(); ++frame) {
      const BvhPose pose = forwardKinematics(m, frame);
      for (std::size_t j = 0; j < m.joints.size(); ++j) {
        const auto& joint = m.joints[j];
        if (joint.hasEndSite) {
          const double d = (pose.endSites.row(j) - pose.positions.row(j)).norm();
          worst = std::max(worst, std::abs(d - joint.endSite.norm()) / joint.endSite.norm());
        }
        if (joint.parent < 0) continue;
        ASSERT_EQ(joint.column(BvhChannel::Xposition), -1) << "test assumes rotations only";
        const double d = (pose.positions.row(j) - pose.positions.row(joint.parent)).norm();
        const double expected = joint.offset.norm();
        if (expected == 0) {
          ASSERT_EQ(d, 0.0) << joint.name << " frame " << frame;
        } else {
          worst = std::max(worst, std::abs(d - expected) / expected);
        }
      }
    }
    EXPECT_LE(worst, 1e-9);
  }
}

TEST(BvhDebian, LocalRotationsAreOrthonormalWithDeterminantOne) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const DebianFile& f : kDebianFiles) {
    SCOPED_TRACE(f.name);
    const BvhMotion m = readDebian(f);
    double worstOrtho = 0, worstDet = 0;
    for (int frame = -1; frame < m.frameCount(); ++frame) {
      for (int j = 0; j < static_cast<int>(m.joints.size()); ++j) {
        const Eigen::Matrix3d r = localRotation(m, frame, j);
        worstOrtho = std::max(worstOrtho, (r.transpose() * r - Eigen::Matrix3d::Identity()).norm());
        worstDet = std::max(worstDet, std::abs(r.determinant() - 1));
      }
    }
    EXPECT_LE(worstOrtho, 1e-12);
    EXPECT_LE(worstDet, 1e-12);
  }
}

TEST(BvhDebian, RestPoseIsTheAccumulatedOffsets) {
  SKIP_WITHOUT_DEBIAN_BVH();
  for (const DebianFile& f : kDebianFiles) {
    SCOPED_TRACE(f.name);
    const BvhMotion m = readDebian(f);
    const BvhPose rest = forwardKinematics(m, -1);
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int k = static_cast<int>(j); k >= 0; k = m.joints[k].parent) sum += m.joints[k].offset;
      EXPECT_LE((rest.positions.row(j).transpose() - sum).norm(), 1e-12) << m.joints[j].name;
      EXPECT_TRUE(rest.rotations[j].isIdentity(0)) << m.joints[j].name;
      const Eigen::Vector3d end = m.joints[j].hasEndSite ? sum + m.joints[j].endSite : sum;
      EXPECT_LE((rest.endSites.row(j).transpose() - end).norm(), 1e-12) << m.joints[j].name;
    }
    EXPECT_EQ(panoman::rootTranslation(m, -1), m.joints[0].offset);
  }
}

// ---------------------------------------------------------------------------------------------
// Conventions, on small files built here

/// A root at the origin with the given rotation channels (values `angles` in the same order)
/// and one child at `childOffset`. Returns the child's position at frame 0.
Eigen::Vector3d childAfterRootRotation(const std::string& channels, const std::string& angles,
                                       const Eigen::Vector3d& childOffset) {
  std::ostringstream s;
  s << "HIERARCHY\nROOT R\n{\n OFFSET 0 0 0\n CHANNELS 3 " << channels << "\n JOINT C\n {\n"
    << "  OFFSET " << childOffset.x() << " " << childOffset.y() << " " << childOffset.z() << "\n"
    << "  CHANNELS 3 Zrotation Xrotation Yrotation\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n"
    << angles << " 0 0 0\n";
  const BvhMotion m = readText(s.str());
  const BvhPose pose = forwardKinematics(m, 0);
  EXPECT_LE(pose.positions.row(0).norm(), 1e-15);
  return pose.positions.row(1).transpose();
}

void expectNear(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected) {
  EXPECT_LE((actual - expected).norm(), 1e-12)
      << "actual " << actual.transpose() << ", expected " << expected.transpose();
}

TEST(BvhKinematics, QuarterTurnAboutEachAxisIsRightHanded) {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  const std::string order = "Zrotation Xrotation Yrotation";
  expectNear(childAfterRootRotation(order, "90 0 0", x), y);   // Rz: x -> y
  expectNear(childAfterRootRotation(order, "0 90 0", y), z);   // Rx: y -> z
  expectNear(childAfterRootRotation(order, "0 90 0", z), -y);  // Rx: z -> -y
  expectNear(childAfterRootRotation(order, "0 0 90", z), x);   // Ry: z -> x
  expectNear(childAfterRootRotation(order, "0 0 90", x), -z);  // Ry: x -> -z
  expectNear(childAfterRootRotation(order, "0 0 -90", x), z);
}

TEST(BvhKinematics, RotationChannelsComposeInTheOrderListed) {
  const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
  // "Z X Y" is R = Rz Rx Ry: Rx takes y to z first, Rz leaves z.
  expectNear(childAfterRootRotation("Zrotation Xrotation Yrotation", "90 90 0", y),
             Eigen::Vector3d::UnitZ());
  // "X Z Y" is R = Rx Rz Ry: Rz takes y to -x first, Rx leaves it.
  expectNear(childAfterRootRotation("Xrotation Zrotation Yrotation", "90 90 0", y),
             -Eigen::Vector3d::UnitX());
  // CMU order "Z Y X", all 90: Rx y = z, Ry z = x, Rz x = y.
  expectNear(childAfterRootRotation("Zrotation Yrotation Xrotation", "90 90 90", y), y);
  // ... and x stays under Rx, goes to -z under Ry, stays under Rz.
  expectNear(
      childAfterRootRotation("Zrotation Yrotation Xrotation", "90 90 90", Eigen::Vector3d::UnitX()),
      -Eigen::Vector3d::UnitZ());
  // Values are taken from the column of their channel, whatever the order.
  expectNear(
      childAfterRootRotation("Yrotation Xrotation Zrotation", "0 0 90", Eigen::Vector3d::UnitX()),
      y);
}

TEST(BvhKinematics, JointRotationMovesItsDescendantsNotItself) {
  const std::string text =
      "HIERARCHY\nROOT R\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\n\tJOINT A\n\t{\n\t\tOFFSET 0 1 0\n\t\tCHANNELS 3 Zrotation "
      "Xrotation Yrotation\n\t\tJOINT B\n\t\t{\n\t\t\tOFFSET 1 0 0\n\t\t\tCHANNELS 3 Zrotation "
      "Xrotation Yrotation\n\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 1 0 0\n\t\t\t}\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.1\n"
      "0 0 0 0 0 0 90 0 0 0 0 0\n"
      "0 0 0 0 0 0 90 0 0 90 0 0\n";
  const BvhMotion m = readText(text);
  BvhPose p = forwardKinematics(m, 0);  // A turned 90 degrees about z
  expectNear(p.positions.row(1).transpose(), Eigen::Vector3d(0, 1, 0));  // A itself stays
  expectNear(p.positions.row(2).transpose(), Eigen::Vector3d(0, 2, 0));  // B swings from (1,1,0)
  expectNear(p.endSites.row(2).transpose(), Eigen::Vector3d(0, 3, 0));
  expectNear(p.endSites.row(1).transpose(), p.positions.row(1).transpose());  // no End Site
  p = forwardKinematics(m, 1);  // B turned 90 more: global rotations compose
  expectNear(p.positions.row(2).transpose(), Eigen::Vector3d(0, 2, 0));
  expectNear(p.endSites.row(2).transpose(), Eigen::Vector3d(-1, 2, 0));
  const Eigen::Matrix3d rz180 = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  EXPECT_LE((p.rotations[2] - rz180).norm(), 1e-12);
  EXPECT_LE((p.rotations[2] - p.rotations[1] * localRotation(m, 1, 2)).norm(), 1e-15);
}

TEST(BvhKinematics, PositionChannelsAddToTheOffsetInTheirOwnColumns) {
  const std::string text =
      "HIERARCHY\nROOT R\n{\n OFFSET 10 0 0\n CHANNELS 6 Zposition Xposition Yposition Zrotation "
      "Xrotation Yrotation\n JOINT C\n {\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition "
      "Zposition Zrotation Xrotation Yrotation\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n"
      "3 1 2 90 0 0 1 0 0 0 0 0\n";
  const BvhMotion m = readText(text);
  expectNear(panoman::rootTranslation(m, 0), Eigen::Vector3d(11, 2, 3));
  expectNear(panoman::rootTranslation(m, -1), Eigen::Vector3d(10, 0, 0));
  expectNear(panoman::localTranslation(m, 0, 1), Eigen::Vector3d(1, 0, 0));
  const BvhPose p = forwardKinematics(m, 0);
  // The child's translation is in the parent's (rotated) frame: Rz(90) x = y.
  expectNear(p.positions.row(1).transpose(), Eigen::Vector3d(11, 3, 3));
  EXPECT_EQ(m.joints[0].column(BvhChannel::Zposition), 0);
  EXPECT_EQ(m.joints[0].column(BvhChannel::Xposition), 1);
  EXPECT_EQ(m.joints[1].column(BvhChannel::Yrotation), 11);
}

TEST(BvhKinematics, FrameAndJointOutOfRangeAreErrors) {
  const BvhMotion m = readText(kSmall);
  expectError([&] { forwardKinematics(m, 2); }, {"forwardKinematics", "frame 2", "[-1, 2)"});
  expectError([&] { forwardKinematics(m, -2); }, {"frame -2"});
  expectError([&] { localRotation(m, 0, 2); }, {"localRotation", "joint 2", "[0, 2)"});
  expectError([&] { panoman::rootTranslation(m, 5); }, {"rootTranslation", "frame 5"});
  EXPECT_NO_THROW(forwardKinematics(m, 1));
}

// ---------------------------------------------------------------------------------------------
// What the reader accepts

TEST(BvhRead, SmallFileParses) {
  const BvhMotion m = readText(kSmall);
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[0].name, "Hips");
  EXPECT_EQ(m.joints[0].line, 2);
  EXPECT_EQ(m.joints[1].name, "Chest");
  EXPECT_EQ(m.joints[1].parent, 0);
  EXPECT_EQ(m.joints[1].offset, Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(m.joints[1].firstChannel, 6);
  EXPECT_TRUE(m.joints[1].hasEndSite);
  EXPECT_FALSE(m.joints[0].hasEndSite);
  EXPECT_EQ(m.joints[1].endSite, Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(m.children(0), std::vector<int>{1});
  EXPECT_EQ(m.frameTime_s, 0.04);
  ASSERT_EQ(m.frameCount(), 2);
  EXPECT_EQ(m.frames(1, 2), 3.0);
  const std::vector<BvhChannel> chest = {BvhChannel::Zrotation, BvhChannel::Xrotation,
                                         BvhChannel::Yrotation};
  EXPECT_EQ(m.joints[1].channels, chest);
  EXPECT_EQ(panoman::bvhChannelName(BvhChannel::Yposition), "Yposition");
}

TEST(BvhRead, CrlfTabsBlankLinesAndByteOrderMarkAreAccepted) {
  std::string text = "\xEF\xBB\xBF";
  for (const std::string& line : linesOf(kSmall)) {
    std::string l = line;
    for (char& c : l) c = c == ' ' ? '\t' : c;
    text += l + " \t\r\n";
    if (line == "MOTION" || line == "{") text += "\r\n \t\r\n";
  }
  const BvhMotion a = readText(kSmall), b = readText(text);
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    EXPECT_EQ(a.joints[j].name, b.joints[j].name);
    EXPECT_EQ(a.joints[j].channels, b.joints[j].channels);
    EXPECT_EQ(a.joints[j].offset, b.joints[j].offset);
  }
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.frameTime_s, b.frameTime_s);
}

TEST(BvhRead, CrlfErrorsReportTheRightLine) {
  std::string text;
  for (const std::string& line : linesOf(smallWithLine(20, "1 2 3 0 0 0 0 0"))) {
    text += line + "\r\n";
  }
  expectBvhError(text, 20, "frame row 2 has 8 numbers; the hierarchy has 9 channels");
}

TEST(BvhRead, JointNamesKeepInnerBlanks) {
  const BvhMotion m = readText(smallWithLine(6, "  JOINT   Bip01 L Thigh  "));
  EXPECT_EQ(m.joints[1].name, "Bip01 L Thigh");
  EXPECT_EQ(m.jointIndex("Bip01 L Thigh"), 1);
}

// Fuzzing regression: a joint name keeps inner control characters (a carriage return before
// other text), and it went into messages as it was, breaking the one-line rule.
TEST(BvhError, JointNamesInMessagesStayOnOneLine) {
  // Line 9 of kSmall is Chest's CHANNELS line; the unknown keyword error names the joint.
  std::vector<std::string> lines = linesOf(kSmall);
  lines.at(5) = "  JOINT Chest\rtop";
  lines.at(8) = "    CHANNEL 3 Zrotation Xrotation Yrotation";
  expectBvhError(joined(lines), 9, "in joint 'Chest?top' (line 6)");
}

TEST(BvhRead, LastLineWithoutLineEnd) {
  std::string text = kSmall;
  text.pop_back();
  EXPECT_EQ(readText(text).frames, readText(kSmall).frames);
}

TEST(BvhRead, RowsBeyondTheFrameCountAreKeptOnRequest) {
  const std::string text = kSmall + "4 5 6 0 0 0 0 0 7\n";
  expectBvhError(text, 21, "a frame row beyond the 2 declared at line 17");
  const BvhMotion m = readText(text, kKeepRows);
  EXPECT_EQ(m.declaredFrames, 2);
  ASSERT_EQ(m.frameCount(), 3);
  EXPECT_EQ(m.frames(2, 0), 4.0);
  EXPECT_EQ(m.frames(2, 8), 7.0);
  // They are still checked like the others.
  expectBvhError(text + "1 2\n", 22, "frame row 4 has 2 numbers", kKeepRows);
  expectBvhError(kSmall + "END\n", 21, "frame row 3 has 1 number;", kKeepRows);
  // Too few rows stay an error.
  std::string padded = smallUpTo(19) + std::string(40, ' ') + "\n";
  expectBvhError(padded, 20, "ends after 1 of the 2 frame rows declared at line 17", kKeepRows);
}

// ---------------------------------------------------------------------------------------------
// Every error path, with the file and line it names

TEST(BvhError, MissingFile) {
  const std::string path = (testDir() / "absent.bvh").string();
  expectError([&] { readBvh(path); }, {path + ": file not found"});
  expectError([&] { readBvh(testDir().string()); }, {"is not a regular file"});
}

TEST(BvhError, NotStartingWithHierarchy) {
  expectBvhError(smallWithLine(1, "HIERARCH"), 1, "expected HIERARCHY at the start");
  expectBvhError(smallWithLine(1, "HIERARCHY please"), 1, "expected HIERARCHY at the start");
  expectBvhError(smallWithLine(1, std::nullopt), 1, "expected HIERARCHY at the start");
  expectBvhError("", 1, "the file is empty");
  expectBvhError(" \n\n", 2, "the file is empty");
  expectBvhError(smallWithLine(2, "JOINT Hips"), 2, "expected ROOT <name>, found 'JOINT Hips'");
}

TEST(BvhError, UnknownKeyword) {
  expectBvhError(smallWithLine(9, "    CHANNEL 3 Zrotation Xrotation Yrotation"), 9,
                 "unknown keyword 'CHANNEL' in joint 'Chest' (line 6)");
  expectBvhError(smallInserting(10, "    SCALE 2"), 10, "unknown keyword 'SCALE'");
  expectBvhError(smallWithLine(10, "    End site"), 10, "unknown keyword 'End'");
  expectBvhError(smallWithLine(16, "MOTIONS"), 16, "unknown keyword 'MOTIONS'");
}

TEST(BvhError, UnbalancedBraces) {
  // A missing '}' makes MOTION land inside the root.
  expectBvhError(smallWithLine(14, std::nullopt), 15,
                 "'MOTION' inside joint 'Hips' (line 2); a '}' is missing");
  expectBvhError(smallInserting(16, "}"), 16, "'}' without a matching '{'");
  expectBvhError(smallWithLine(7, std::nullopt), 7,
                 "expected '{' after JOINT 'Chest' (line 6), found 'OFFSET 0 1 0'");
  expectBvhError(smallWithLine(11, std::nullopt), 11, "expected '{' after End Site (line 10)");
  expectBvhError(smallInserting(10, "    {"), 10, "unexpected '{' in joint 'Chest'");
  expectBvhError(smallWithLine(6, "  JOINT Chest {"), 6, "contains a brace");
}

TEST(BvhError, MissingOffset) {
  expectBvhError(smallWithLine(8, std::nullopt), 8,
                 "joint 'Chest' (line 6) has no OFFSET before its CHANNELS");
  expectBvhError(smallWithLine(12, std::nullopt), 12,
                 "the End Site of joint 'Chest' (line 10) has no OFFSET");
  expectBvhError(smallWithLine(8, "    OFFSET 0 1"), 8, "OFFSET needs 3 numbers, found 2");
  expectBvhError(smallWithLine(8, "    OFFSET 0 1 0 0"), 8, "OFFSET needs 3 numbers, found 4");
  expectBvhError(smallWithLine(8, "    OFFSET 0 one 0"), 8, "cannot read 'one' as a number");
  expectBvhError(smallInserting(9, "    OFFSET 0 1 0"), 9, "already has its OFFSET");
}

TEST(BvhError, MissingChannels) {
  expectBvhError(
      smallWithLine(9, std::nullopt), 9,
      "joint 'Chest' (line 6) has no CHANNELS line: expected CHANNELS, found 'End Site'");
  expectBvhError(smallWithLine(5, std::nullopt), 5, "joint 'Hips' (line 2) has no CHANNELS line");
  expectBvhError(smallInserting(13, "      CHANNELS 3 Zrotation Xrotation Yrotation"), 13,
                 "an End Site has no CHANNELS");
  expectBvhError(smallInserting(10, "    CHANNELS 3 Zrotation Xrotation Yrotation"), 10,
                 "already has its CHANNELS");
}

TEST(BvhError, ChannelCountOrName) {
  expectBvhError(smallWithLine(9, "    CHANNELS 4 Zrotation Xrotation Yrotation Xposition"), 9,
                 "channel count must be 3 or 6, found 4");
  expectBvhError(smallWithLine(9, "    CHANNELS 0"), 9, "channel count must be 3 or 6, found 0");
  expectBvhError(smallWithLine(9, "    CHANNELS three Zrotation Xrotation Yrotation"), 9,
                 "CHANNELS needs a channel count");
  expectBvhError(smallWithLine(9, "    CHANNELS 3 Zrotation Xrotation"), 9,
                 "CHANNELS 3 lists 2 channel names");
  expectBvhError(smallWithLine(9, "    CHANNELS 3 Zrotation Xrotation Wrotation"), 9,
                 "unknown channel 'Wrotation'");
  expectBvhError(smallWithLine(9, "    CHANNELS 3 Zrotation Xrotation zrotation"), 9,
                 "unknown channel 'zrotation'");
  expectBvhError(smallWithLine(9, "    CHANNELS 3 Zrotation Xrotation Zrotation"), 9,
                 "channel 'Zrotation' is listed twice");
}

TEST(BvhError, DuplicateJointName) {
  expectBvhError(smallWithLine(6, "  JOINT Hips"), 6,
                 "duplicate joint name 'Hips' (first at line 2)");
  expectBvhError(smallWithLine(6, "  JOINT"), 6, "JOINT needs a name");
}

TEST(BvhError, EndSiteMisuse) {
  expectBvhError(smallInserting(14, "    End Site\n    {\n      OFFSET 0 1 0\n    }"), 14,
                 "joint 'Chest' has a second End Site (first at line 10)");
  expectBvhError(smallInserting(13, "      JOINT Inner"), 13, "an End Site cannot contain joints");
}

TEST(BvhError, SecondRoot) {
  expectBvhError(smallInserting(16, "ROOT Other"), 16, "a second ROOT");
  expectBvhError(smallWithLine(6, "  ROOT Chest"), 6, "ROOT inside joint 'Hips' (line 2)");
  expectBvhError(smallInserting(16, "JOINT Loose"), 16, "outside the hierarchy");
}

TEST(BvhError, MotionSectionMissing) {
  expectBvhError(smallUpTo(15), 15, "MOTION section missing: the file ends after the hierarchy");
  expectBvhError(smallWithLine(16, std::nullopt), 16, "MOTION section missing: 'Frames: 2'");
  expectBvhError(smallUpTo(16), 16, "the file ends after MOTION; expected 'Frames: <count>'");
  expectBvhError(smallWithLine(17, "Frame Time: 0.04"), 17, "expected 'Frames: <count>'");
}

TEST(BvhError, FramesNotAPositiveInteger) {
  for (const char* bad : {"0", "-2", "2.5", "two", "1e3", "99999999999999999999999"}) {
    SCOPED_TRACE(bad);
    expectBvhError(smallWithLine(17, std::string("Frames: ") + bad), 17,
                   "'Frames:' needs a positive integer");
  }
  expectBvhError(smallWithLine(17, "Frames:"), 17, "expected 'Frames: <count>'");
  expectBvhError(smallWithLine(17, "Frames: 2 3"), 17, "expected 'Frames: <count>'");
}

TEST(BvhError, FramesMoreThanTheFileCanHold) {
  // 2 rows of 9 one-digit numbers are 36 bytes; 3 rows need at least 3 * 18 - 1 = 53.
  expectBvhError(smallWithLine(17, "Frames: 3"), 17,
                 "'Frames: 3' cannot be right: 3 rows of 9 numbers need at least 2 bytes per "
                 "number, but only 36 bytes follow line 18");
}

TEST(BvhError, HugeFrameCountIsRejectedBeforeAllocating) {
  // 999999999999 rows of 9 doubles would be 72 TB: allocating first would throw std::bad_alloc,
  // not this panoman::Error. 50000000 rows (3.6 GB) might be allocatable; they are rejected by
  // the same size check, before the table exists.
  for (const char* count : {"999999999999", "50000000", "9223372036854775807"}) {
    SCOPED_TRACE(count);
    expectBvhError(smallWithLine(17, std::string("Frames: ") + count), 17,
                   "'Frames: " + std::string(count) + "' cannot be right");
  }
}

TEST(BvhError, FrameTimeNotPositive) {
  for (const char* bad : {"0", "-0.04", "nan", "inf", "soon", "1e999"}) {
    SCOPED_TRACE(bad);
    expectBvhError(smallWithLine(18, std::string("Frame Time: ") + bad), 18,
                   "'Frame Time:' needs a positive number of seconds");
  }
  expectBvhError(smallWithLine(18, "Frame Time:"), 18, "expected 'Frame Time: <seconds>'");
  expectBvhError(smallWithLine(18, "FrameTime: 0.04"), 18, "expected 'Frame Time: <seconds>'");
  expectBvhError(smallUpTo(17), 17, "the file ends after 'Frames:'");
}

TEST(BvhError, RowWithTooFewOrTooManyNumbers) {
  // (Longer numbers, or the file would be too short for its two rows, an earlier error.)
  expectBvhError(smallWithLine(20, "1.5 2.5 3.5 0 0 0 0 0"), 20,
                 "frame row 2 has 8 numbers; the hierarchy has 9 channels");
  expectBvhError(smallWithLine(20, "1 2 3 0 0 0 0 0"), 17, "'Frames: 2' cannot be right");
  expectBvhError(smallWithLine(19, "0 0 0 0 0 0 0 0 0 0"), 19,
                 "frame row 1 has 10 numbers; the hierarchy has 9 channels");
  // A row split over two lines is two wrong rows.
  expectBvhError(smallWithLine(19, "0 0 0 0\n0 0 0 0 0"), 19, "frame row 1 has 4 numbers");
  expectBvhError(smallWithLine(20, "1 2 3 0 0 0 0 0 x"), 20,
                 "frame row 2, column 9 (Chest Yrotation): cannot read 'x' as a number");
}

TEST(BvhError, NanOrInfiniteValue) {
  expectBvhError(smallWithLine(20, "1 2 nan 0 0 0 0 0 0"), 20,
                 "frame row 2, column 3 (Hips Zposition): 'nan' is not a finite number");
  expectBvhError(smallWithLine(20, "1 2 3 0 0 0 -inf 0 0"), 20,
                 "column 7 (Chest Zrotation): '-inf' is not a finite number");
  expectBvhError(smallWithLine(19, "0 0 0 1e999 0 0 0 0 0"), 19, "'1e999' is not a finite number");
  expectBvhError(smallWithLine(8, "    OFFSET 0 inf 0"), 8, "OFFSET value 'inf' is not a finite");
}

TEST(BvhError, TrailingGarbage) {
  expectBvhError(kSmall + "END\n", 21, "unexpected text after the last frame row: 'END'");
  expectBvhError(kSmall + "\n\n1 2\n", 23, "unexpected text after the last frame row: '1 2'");
  expectBvhError(kSmall + "0 0 0 0 0 0 0 0 0\n", 21, "a frame row beyond the 2 declared");
  EXPECT_NO_THROW(readText(kSmall + "\n \t\n\r\n"));
}

TEST(BvhError, TruncatedFile) {
  expectBvhError(smallUpTo(9), 9, "the file ends inside joint 'Chest' (line 6)");
  expectBvhError(smallUpTo(10), 10, "the file ends after End Site (line 10); expected '{'");
  expectBvhError(smallUpTo(12), 12, "the file ends inside the End Site of joint 'Chest'");
  expectBvhError(smallUpTo(2), 2, "the file ends after ROOT 'Hips' (line 2)");
  expectBvhError(smallUpTo(1), 1, "the file ends after HIERARCHY");
  // Enough bytes for the declared rows, but only one row.
  expectBvhError(smallUpTo(19) + std::string(40, ' ') + "\n", 20,
                 "the file ends after 1 of the 2 frame rows declared at line 17; it is truncated");
  // Cut in the middle of the last row.
  std::string cut = smallWithLine(19, "0 0 0 0 0 0 0 0 0" + std::string(20, ' '));
  cut.resize(cut.size() - 8);
  expectBvhError(cut, 20, "frame row 2 has 5 numbers");
}

}  // namespace
