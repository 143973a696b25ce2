// eval / best / map / render, written once over a Backend (local file or
// remote scene): they run the query, draw the pictures asked for, and print
// the answer (docs/interface.md "JSON fields"). Each returns the exit code.
#pragma once

#include <optional>
#include <string>

#include "backend.h"
#include "output.h"

namespace vopt::cli {

int RunEval(Backend& backend, const Output& out, engine::Pose pose);

// How a view's picture is written (render --png, best --png): rendered at
// width x height (0: the scene's image) and, unless plain, annotated
// (plot::AnnotateView: the volume box's outline and an axes triad
// projected by the render's camera, the transfer function's colour bar
// over the value range, a title with the volume, step, pose and score).
struct PictureOptions {
  int width = 0, height = 0;
  bool plain = false;
  bool transparent = false;  // alpha from the opacity (docs/spec.md §3), the drawing over it opaque
};

// png: where to write the best view's image ("" for none); with several
// top views their contact sheet, each tile at `picture`'s size.
int RunBest(Backend& backend, const Output& out, const BestQuery& query, const std::string& png,
            const PictureOptions& picture = {});

// png: where to write the sphere map ("" for none); with a picture the
// search runs too (`search`) and its answer and path are drawn.
int RunMap(Backend& backend, const Output& out, const ViewSetSpec& set, const BestQuery& search,
           const std::string& png);

// width/height 0: the scene's image size. Annotated unless `plain`: its
// title's score is an evaluation of the pose at the scene's image.
int RunRender(Backend& backend, const Output& out, engine::Pose pose, bool use_best, const std::string& png,
              const PictureOptions& picture = {});

// The sphere map picture of a map answer, with the search's answer and path
// when given; titled with the scene's facts.
// "NAME · step N · W×H · ESTIMATOR" (the estimator in effect), then
// " · linear binning" and " · r2 offsets" where those are set.
std::string FactsTitle(const SceneFacts& facts);

engine::Image MapPicture(const MapReply& map, const engine::BestViewResult* search, const SceneFacts& facts);

// A map answer's landscape is flat: its best and worst views score the
// same, or its best view scores 0 bits.
bool FlatMap(const MapReply& map);
// The warnings about a map (unless --quiet): a flat landscape, and fewer
// than 1 % of its ray samples visible (naming the option to change).
void WarnAboutMap(const MapReply& map, const SceneFacts& facts, bool remote, const Output& out);

}  // namespace vopt::cli
