// Pictures of a processed frame for `sqgrasp detect`, `demo` and `pick` (docs/output.md,
// "Pictures"): the PNG overlay of --png (draw/overlay.hpp), and the grippers added to the
// PLY scene of --ply.
#pragma once

#include "cli.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/io/ply.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/pipeline/pipeline_options.hpp"

namespace sqgrasp::cli {

// The flags, for Args::Parse and the usage texts.
inline constexpr const char* kPictureValueFlag = "--png";
inline constexpr const char* kPictureUsage =
    "  --png FILE      write a picture of what the frame saw and decided: the camera image\n"
    "                  (RGB, else shaded depth), plane tinted, objects coloured with their\n"
    "                  ids, superquadric outlines (dashed where hidden), the best grasp's\n"
    "                  gripper (green) and the other grasps (yellow); same input, same bytes\n"
    "  --png-rejected  also the rejected grasp candidates (red) and a legend of reasons\n"
    "  --png-timing    the frame's time in the caption (the bytes then vary)\n"
    "  --png-small     the background's colours rounded to 4 levels a channel: files about\n"
    "                  a quarter the size, for documentation\n";

// With --png: renders `frame` (made from `cloud` with `options`) and writes the PNG.
// `stated` are the intrinsics the frame was made with when known (a synthetic camera);
// else they are recovered from the cloud's organized points. InputError for a cloud that
// has no image (unorganized) or whose points are not a pinhole image of their grid.
void WritePictureIfAsked(const Args& args, const OrganizedCloud& cloud, const FrameResult& frame,
                         const PipelineOptions& options, const Intrinsics* stated = nullptr);

// Appends the decision to a PLY scene, in the output frame and the PNG's colours: the best
// grasp's gripper (fingers and palm as boxes) at the grasp and, lighter, at its pre-grasp,
// the approach between them as a thin bar, and every other accepted grasp as a thin gripper.
void AppendGraspMeshes(const FrameResult& frame, const GripperOptions& gripper, io::PlyData* ply);

}  // namespace sqgrasp::cli
