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

// png: where to write the best view's image ("" for none).
int RunBest(Backend& backend, const Output& out, const BestQuery& query, const std::string& png);

// png: where to write the sphere map ("" for none); with a picture the
// search runs too (`search`) and its answer and path are drawn.
int RunMap(Backend& backend, const Output& out, const ViewSetSpec& set, const BestQuery& search,
           const std::string& png);

// width/height 0: the scene's image size.
int RunRender(Backend& backend, const Output& out, engine::Pose pose, int width, int height, bool use_best,
              const std::string& png);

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
