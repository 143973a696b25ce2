// The explicit queries: evaluate, best view (the steering pose when warm),
// map and render, each on its scene's strand, batch by batch through the
// engine's turns and the scene's view cache.
#include <algorithm>

#include "detail/scene_core_impl.h"
#include "vopt/core/scene_core.h"

namespace vopt::core {

using engine::Pose;
using engine::Status;
using engine::StatusOr;
using engine::ViewResult;
using Clock = std::chrono::steady_clock;

namespace {
// `control` with its yield lending the engine from `turn` (a long engine
// call, a large render or view, is split into turns: engine::EvalControl::yield).
engine::EvalControl Lending(const engine::EvalControl& control, detail::EngineTurns::Turn* turn) {
  engine::EvalControl lent = control;
  lent.yield = [turn] { turn->Yield(); };
  return lent;
}
}  // namespace

size_t SceneCore::Impl::TurnViews() const {
  return TurnViewsFor(options.turn_views, engine->kind());
}

engine::BatchEvaluator SceneCore::Impl::ScanEvaluator(Scene& s, const Snap& snap, const engine::OptimiserOptions& opt,
                                                      const engine::EvalControl& control, double* engine_ms,
                                                      int* cached) {
  if (opt.scan_width <= 0 || opt.scan_height <= 0) return nullptr;
  return Evaluator(s, snap, engine::ScanConfig(engine::WithMetric(snap.settings.view, opt), opt), control, CoreOptions::kBestView, engine_ms, cached);
}

engine::BatchEvaluator SceneCore::Impl::Evaluator(Scene& s, const Snap& snap, const engine::ViewConfig& view,
                                                  const engine::EvalControl& control, CoreOptions::Call kind,
                                                  double* engine_ms, int* cached, bool use_cache) {
  return [this, &s, &snap, view, control, kind, engine_ms, cached, use_cache](std::span<const Pose> poses)
             -> StatusOr<std::vector<ViewResult>> {
    if (control.cancelled && control.cancelled()) return engine::Cancelled("cancelled between batches");
    const int w = view.camera.width, h = view.camera.height;
    s.cache.Key(snap.generation, snap.config_version, view.metric.view_metric);
    std::vector<ViewResult> out(poses.size());
    std::vector<Pose> miss;
    std::vector<size_t> where;
    for (size_t i = 0; i < poses.size(); ++i) {
      if (const ViewResult* v = use_cache ? s.cache.Find(w, h, poses[i]) : nullptr) {
        out[i] = *v;
      } else {
        miss.push_back(poses[i]);
        where.push_back(i);
      }
    }
    const int hits = static_cast<int>(poses.size() - miss.size());
    *cached += hits;
    counters.cached_views += static_cast<uint64_t>(hits);
    // One engine turn per `turn_views` views: another scene's push or query
    // waits for at most one turn.
    const size_t per_turn = TurnViews();
    for (size_t begin = 0; begin < miss.size(); begin += per_turn) {
      if (begin > 0 && control.cancelled && control.cancelled()) return engine::Cancelled("cancelled between batches");
      const size_t count = std::min(per_turn, miss.size() - begin);
      const std::span<const Pose> part(miss.data() + begin, count);
      StatusOr<std::vector<ViewResult>> r = engine::Internal("not evaluated");
      double ms = 0;
      {
        auto turn = turns.Take(/*priority=*/false, snap.turn_key);
        const auto e0 = Clock::now();
        r = engine->EvaluateViews(*snap.volume, view, part, Lending(control, &turn));
        ms = MsSince(e0);
      }
      *engine_ms += ms;
      if (options.on_engine_call) options.on_engine_call(kind, ms, count);
      if (!r.ok()) return r.status();
      if (r->size() != count) return engine::Internal("the engine returned a batch of the wrong size");
      counters.evaluations += count;
      for (size_t j = 0; j < count; ++j) {
        if (use_cache) s.cache.Put(w, h, (*r)[j]);
        out[where[begin + j]] = std::move((*r)[j]);
      }
    }
    for (auto& v : out) v.camera = CameraOf(snap, view.camera, v.pose);
    return out;
  };
}

void SceneCore::Evaluate(const std::string& name, std::vector<Pose> poses, QueryControl control,
                         Done<EvaluateReply> done) {
  Impl* impl = impl_.get();
  impl->Submit<EvaluateReply>(
      name, "EvaluateView", std::move(control), std::move(done),
      [impl, poses = std::move(poses)](Scene& s, const Snap& snap, const engine::EvalControl& c)
          -> StatusOr<EvaluateReply> {
        EvaluateReply reply;
        auto evaluate =
            impl->Evaluator(s, snap, snap.settings.view, c, CoreOptions::kEvaluate, &reply.engine_ms, &reply.cached);
        VOPT_ASSIGN_OR_RETURN(reply.views, evaluate(poses));
        reply.step = snap.step;
        return reply;
      });
}

void SceneCore::BestView(const std::string& name, BestViewQuery query, QueryControl control,
                         Done<BestViewReply> done) {
  Impl* impl = impl_.get();
  impl->Submit<BestViewReply>(
      name, "BestView", std::move(control), std::move(done),
      [impl, query = std::move(query)](Scene& s, const Snap& snap, const engine::EvalControl& c)
          -> StatusOr<BestViewReply> {
        const auto t0 = Clock::now();
        BestViewReply reply;
        engine::OptimiserOptions opt = engine::ApplyOverrides(snap.settings.optimiser, query.overrides);
        reply.effective = opt;
        reply.effective.seeds.clear();
        opt.seeds = query.seeds;
        opt = engine::ForImage(std::move(opt), snap.settings.view.camera.width, snap.settings.view.camera.height);
        VOPT_RETURN_IF_ERROR(engine::ValidateOptimiserOptions(opt).WithContext("optimiser"));
        if (query.reference) VOPT_RETURN_IF_ERROR(engine::ValidateReferenceOptions(*query.reference));
        std::optional<Pose> previous;
        if (query.warm_start && snap.last_pose) previous = snap.last_pose;
        reply.warm_started = previous.has_value();

        int cached = 0;
        auto inner = impl->Evaluator(s, snap, engine::WithMetric(snap.settings.view, opt), c, CoreOptions::kBestView, &reply.engine_ms, &cached);
        engine::BatchEvaluator scan = impl->ScanEvaluator(s, snap, opt, c, &reply.engine_ms, &cached);
        BestViewProgress prog;
        prog.max_evals = opt.max_evals;
        prog.scan_views = opt.starts > 0 ? opt.coarse_views : 0;
        const bool maximise = opt.objective == engine::Objective::kMaximize;
        engine::BatchEvaluator evaluate = inner;
        if (query.progress) {
          evaluate = [&](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
            auto r = inner(poses);
            if (!r.ok()) return r;
            for (const auto& v : *r) {
              const bool better = maximise ? v.mi.mi_bits > prog.best_bits : v.mi.mi_bits < prog.best_bits;
              if (!prog.have_best || better) {
                prog.have_best = true;
                prog.best_bits = v.mi.mi_bits;
                prog.best_pose = v.pose;
              }
            }
            prog.evaluations += static_cast<int>(r->size());
            query.progress(prog);
            return r;
          };
          if (scan) {  // a scan at another image size counts, but its values are not the query's
            scan = [&, inner_scan = scan](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
              auto r = inner_scan(poses);
              if (!r.ok()) return r;
              prog.evaluations += static_cast<int>(r->size());
              query.progress(prog);
              return r;
            };
          }
        }
        VOPT_ASSIGN_OR_RETURN(SteeringAnswer a, SteerBestView(evaluate, opt, previous, query.warm_start, snap.settings.steering,
                                                              query.reference, scan));
        reply.answer = std::move(a.global);
        for (auto& v : reply.answer.search.top_views) v.camera = impl->CameraOf(snap, snap.settings.view.camera, v.pose);
        reply.best = a.chosen;
        reply.best.camera = impl->CameraOf(snap, snap.settings.view.camera, a.pose);
        reply.pose = a.pose;
        reply.move = a.move;
        if (query.reference && query.reference->setting_width > 0) {
          engine::ReferenceOptions ro = *query.reference;
          ro.objective = opt.objective;
          auto fine = impl->Evaluator(s, snap, engine::SettingReferenceConfig(engine::WithMetric(snap.settings.view, opt), ro), c,
                                      CoreOptions::kBestView, &reply.engine_ms, &cached, /*use_cache=*/false);
          VOPT_ASSIGN_OR_RETURN(reply.answer.setting, engine::MeasureSettingError(fine, a.pose, ro));
        }
        for (const auto& p : reply.move.path) {
          reply.path_cameras.push_back(impl->CameraOf(snap, snap.settings.view.camera, p));
        }
        reply.evaluations = a.evaluations;
        reply.budget_limited = a.budget_limited;
        reply.step = snap.step;

        StepResult r;
        r.step = snap.step;
        r.pose = reply.pose;
        r.mi_bits = reply.best.mi.mi_bits;
        r.evaluations = reply.evaluations;
        r.converged = reply.answer.search.converged;
        r.noise_bits = reply.answer.search.noise_bits;
        r.margin_bits = reply.answer.search.margin_bits;
        r.budget_limited = reply.budget_limited;
        r.elapsed_ms = MsSince(t0);
        r.unix_ms = UnixMs();
        r.camera = *reply.best.camera;
        r.move = reply.move;
        r.path_cameras = reply.path_cameras;
        const StepResult recorded = r;
        impl->Record(s, snap, std::move(r), /*steer=*/true, /*notify=*/false);
        impl->NotifyObservers(s, recorded);  // metrics: every steering pose, the watchers' or not
        return reply;
      });
}

void SceneCore::Map(const std::string& name, std::vector<Pose> poses, std::function<void(size_t, size_t)> progress,
                    QueryControl control, Done<MapReply> done) {
  Impl* impl = impl_.get();
  impl->Submit<MapReply>(name, "MapViews", std::move(control), std::move(done),
                         [impl, poses = std::move(poses), progress = std::move(progress)](
                             Scene& s, const Snap& snap, const engine::EvalControl& c) -> StatusOr<MapReply> {
                           if (poses.empty()) return engine::InvalidArgument("map: the view set is empty");
                           MapReply reply;
                           int cached = 0;
                           auto evaluate = impl->Evaluator(s, snap, snap.settings.view, c, CoreOptions::kMap,
                                                           &reply.engine_ms, &cached);
                           VOPT_ASSIGN_OR_RETURN(reply.map, engine::AnswerMap(evaluate, poses, progress));
                           reply.step = snap.step;
                           return reply;
                         });
}

void SceneCore::Render(const std::string& name, RenderQuery query, QueryControl control, Done<RenderReply> done) {
  Impl* impl = impl_.get();
  impl->Submit<RenderReply>(
      name, "RenderView", std::move(control), std::move(done),
      [impl, query, name](Scene&, const Snap& snap, const engine::EvalControl& c) -> StatusOr<RenderReply> {
        engine::ViewConfig view = snap.settings.view;
        if (query.width > 0) view.camera.width = query.width;
        view.camera.transparent = query.transparent;
        if (query.height > 0) view.camera.height = query.height;
        Pose pose = query.pose;
        if (query.use_best) {
          if (!snap.last_pose) return engine::FailedPrecondition("use_best_pose: scene '" + name + "' has no best pose yet");
          pose = *snap.last_pose;
        }
        RenderReply reply;
        {
          auto turn = impl->turns.Take(false, snap.turn_key);
          const auto e0 = Clock::now();
          VOPT_ASSIGN_OR_RETURN(reply.image, impl->engine->Render(*snap.volume, view, pose, Lending(c, &turn)));
          reply.engine_ms = MsSince(e0);
        }
        if (impl->options.on_engine_call) impl->options.on_engine_call(CoreOptions::kRender, reply.engine_ms, 1);
        reply.pose = engine::CanonicalPose(pose);
        reply.camera = impl->CameraOf(snap, view.camera, pose);
        reply.step = snap.step;
        return reply;
      });
}

}  // namespace vopt::core
