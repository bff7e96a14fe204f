#pragma once
// Reading relative pose sequences (text files, one pose per line) in the formats of
// docs/file-formats.md#pose-files
// (`jointscan estimate`). Each pose is B_from_A, p_B = R p_A + t, the pose of A seen from B.
//   xyzq: whitespace-separated `x y z qx qy qz qw`, extra columns ignored, `#` comments;
//   tum:  `timestamp x y z qx qy qz qw` (TUM RGB-D trajectory format, `#` comments);
//   csv:  a header line naming at least tx,ty,tz,qx,qy,qz,qw (other columns ignored).
// Quaternions are normalised. A missing or empty file, a wrong column count, a non-numeric,
// NaN or infinite entry, or a zero quaternion is an InputError "file:line: what".
#include <istream>
#include <string>
#include <vector>

#include "jointscan/core/rotation.hpp"

namespace jointscan {

enum class PoseFormat { automatic, xyzq, tum, csv };

// "auto", "xyzq", "tum", "csv" -> PoseFormat; UsageError for anything else.
PoseFormat parse_pose_format(const std::string& name);
const char* pose_format_name(PoseFormat format);

// Automatic detection looks at the first line that is neither blank nor a `#` comment:
// containing a comma -> csv; exactly 8 columns -> tum; otherwise xyzq. (An xyzq file with
// one extra column therefore needs --format xyzq.)
struct PoseFile {
  PoseFormat format = PoseFormat::xyzq;  // the format read (detected or given)
  std::vector<RigidPose> poses;          // B_from_A
  std::vector<int> lines;                // 1-based source line of each pose
};

// Only a regular file is read (not a directory, device or pipe), of at most 256 MiB.
PoseFile read_pose_file(const std::string& path, PoseFormat format = PoseFormat::automatic);

// The same for text from any stream; `source` names it in messages. Throws only InputError,
// and keeps nothing but the poses read (docs/robustness.md).
PoseFile parse_pose_text(std::istream& in, const std::string& source,
                         PoseFormat format = PoseFormat::automatic);

}  // namespace jointscan
