// Registration of a depth-camera cloud (a stored blob) to a stored model, and hand-eye
// calibration. T_base_model = T_base_camera · T_camera_model is what a session uses.
#include <set>

#include "cloud_reader.h"
#include "json_transform.h"
#include "model_cache.h"
#include "registration/hand_eye.h"
#include "registration/model_registration.h"
#include "services.h"
#include "store/catalog_store.h"
#include "util/clock.h"

namespace cranio::server {
namespace {

[[noreturn]] void invalid(const std::string& field, const std::string& message) {
  invalid_field(field, message);
}

// No camera or skull point lies farther than this from the frames' origins (the cloud reader
// refuses the same): beyond it a coordinate is an error, and it would overflow the grids.
constexpr double kMaxCoordinateMm = 100'000;

Eigen::Vector3d vec3(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    invalid(field, "must be [x, y, z] in mm");
  const Eigen::Vector3d v(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
  if (!(v.cwiseAbs().maxCoeff() <= kMaxCoordinateMm))
    invalid(field, "lies beyond 100 m (coordinates are in mm)");
  return v;
}

Eigen::Isometry3d near_transform(const json& j, const std::string& field) {
  const Eigen::Isometry3d T = rigid_from_json(j, field);
  if (!(T.translation().cwiseAbs().maxCoeff() <= kMaxCoordinateMm))
    invalid(field, "translates beyond 100 m (transforms are in mm)");
  return T;
}

json registration_json(const RegistrationRow& r) {
  json out = r.result;
  out["id"] = r.id;
  out["model_id"] = r.model_id;
  out["cloud_hash"] = r.cloud_hash;
  out["created_at"] = r.created_at;
  out["href"] = "/api/v1/registrations/" + std::to_string(r.id);
  return out;
}

}  // namespace

void register_registration_routes(Router& router, Services& s) {
  router.add(
      http::verb::post, "/api/v1/registrations", auth::Role::kOperator, [&s](RequestContext& ctx) {
        const json& body = ctx.json_body();
        static const std::set<std::string> kKnown = {
            "model_id",  "cloud_hash", "unit",   "T_base_camera", "initial_T_camera_model",
            "landmarks", "plan_id",    "options"};
        for (const auto& [key, value] : body.items())
          if (!kKnown.count(key)) invalid(key, "unknown field");
        if (!body.contains("model_id") || !body["model_id"].is_number_integer())
          invalid("model_id", "is required (integer)");
        if (!body.contains("cloud_hash") || !body["cloud_hash"].is_string())
          invalid("cloud_hash", "is required: upload the cloud with POST /api/v1/blobs first");
        if (!body.contains("unit") || !body["unit"].is_string())
          invalid("unit", "is required: \"m\" or \"mm\" (what the cloud's coordinates are in)");
        const int64_t model_id = body["model_id"];
        const std::string cloud_hash = body["cloud_hash"];
        const auto model = s.catalog.model(model_id);
        if (!model) invalid("model_id", "refers to no model");
        const std::string mesh_hash = model->mesh_hash;
        if (!storage::BlobStore::is_valid_hash(cloud_hash) || !s.blobs.contains(cloud_hash))
          invalid("cloud_hash", "refers to no stored blob");
        registration::ModelRegistrationOptions mo;
        registration::RegistrationOptions& o = mo.base;
        o.fine_method = "robust";
        Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
        if (body.contains("T_base_camera"))
          T_base_camera = near_transform(body["T_base_camera"], "T_base_camera");
        if (body.contains("initial_T_camera_model"))
          o.initial =
              near_transform(body["initial_T_camera_model"], "initial_T_camera_model").inverse();
        if (body.contains("landmarks")) {
          if (!body["landmarks"].is_array()) invalid("landmarks", "must be an array of pairs");
          for (size_t i = 0; i < body["landmarks"].size(); ++i) {
            const json& l = body["landmarks"][i];
            const std::string f = "landmarks[" + std::to_string(i) + "]";
            if (!l.is_object() || !l.contains("camera_mm") || !l.contains("model_mm"))
              invalid(f, "must be {\"camera_mm\": [x,y,z], \"model_mm\": [x,y,z]}");
            o.landmarks.push_back(
                {vec3(l["camera_mm"], f + ".camera_mm"), vec3(l["model_mm"], f + ".model_mm")});
          }
        }
        if (body.contains("plan_id")) {
          if (!body["plan_id"].is_number_integer()) invalid("plan_id", "must be an integer");
          const auto plan = s.catalog.plan(body["plan_id"].get<int64_t>());
          if (!plan || plan->model_id != model_id)
            invalid("plan_id", "refers to no plan of this model");
          o.tre_point_mm =
              vec3(json::parse(s.blobs.read(plan->result_hash))["frame"]["origin_mm"], "plan");
        }
        const json options = body.value("options", json::object());
        if (!options.is_object()) invalid("options", "must be an object");
        for (const auto& [key, value] : options.items()) {
          if (key == "global_method") {
            if (!value.is_string() || (value != "rotation_search" && value != "fpfh"))
              invalid("options.global_method", "must be \"rotation_search\" or \"fpfh\"");
            mo.global_method = value.get<std::string>();
            continue;
          }
          if (key == "fine_method") {
            if (!value.is_string()) invalid("options.fine_method", "must be a string");
            o.fine_method = value.get<std::string>();
            if (o.fine_method != "robust" && o.fine_method != "point_to_plane" &&
                o.fine_method != "gicp")
              invalid("options.fine_method", "must be \"robust\", \"point_to_plane\" or \"gicp\"");
            continue;
          }
          double* field = key == "coarse_voxel_mm"     ? &o.coarse_voxel_mm
                          : key == "fine_voxel_mm"     ? &o.fine_voxel_mm
                          : key == "inlier_mm"         ? &o.inlier_mm
                          : key == "normal_radius_mm"  ? &o.normal_radius_mm
                          : key == "feature_radius_mm" ? &o.feature_radius_mm
                                                       : nullptr;
          if (key == "icp_iterations") {
            if (!value.is_number_integer()) invalid("options.icp_iterations", "must be an integer");
            o.icp_iterations = value.get<int>();
            continue;
          }
          if (!field) invalid("options." + key, "unknown option");
          if (!value.is_number()) invalid("options." + key, "must be a number");
          *field = value.get<double>();
        }
        // The PCA and FPFH radii reach PCL in this process: a radius of metres makes the
        // neighbour searches quadratic.
        if (!(o.normal_radius_mm > 0 && o.normal_radius_mm <= 20))
          invalid("options.normal_radius_mm", "must be in (0, 20]");
        if (!(o.feature_radius_mm > 0 && o.feature_radius_mm <= 50))
          invalid("options.feature_radius_mm", "must be in (0, 50]");
        if (o.fine_method == "robust") {
          // The robust stage's own grid and iteration cap (the PCL stage's meaning differs).
          if (options.contains("fine_voxel_mm")) {
            if (!(o.fine_voxel_mm > 0 && o.fine_voxel_mm <= mo.icp.coarse_voxel_mm))
              invalid("options.fine_voxel_mm", "must be in (0, 6] for the robust fine stage");
            mo.icp.fine_voxel_mm = o.fine_voxel_mm;
          }
          if (options.contains("icp_iterations")) {
            if (!(o.icp_iterations >= 1 && o.icp_iterations <= 200))
              invalid("options.icp_iterations",
                      "must be 1..200 (per stage) for the robust fine stage");
            mo.icp.max_iterations_per_stage = o.icp_iterations;
          }
        }
        registration::RegistrationResult r;
        try {
          const auto unit = registration::parse_unit(body["unit"].get<std::string>());
          const auto cloud =
              read_cloud_in_child(s.blobs.read(cloud_hash), unit, s.config.data_dir / "tmp",
                                  import_limits(s.config.import_timeout_s));
          const auto surface = s.models.surface(mesh_hash);
          if (o.fine_method == "robust") {
            r = registration::register_to_model(*surface, cloud, mo);
          } else {
            registration::Cloud samples;
            samples.reserve(surface->size());
            for (const auto& p : surface->points()) samples.push_back(p.cast<double>());
            r = registration::register_surface(cloud, samples, o);
          }
        } catch (const registration::RegistrationError& e) {
          json details = e.details();
          if (details.contains("field") && options.contains(details["field"].get<std::string>()))
            details["field"] = "options." + details["field"].get<std::string>();
          if (e.code() == "invalid_parameter" && details.contains("field") &&
              details["field"] == "unit")
            throw ApiError(http::status::unprocessable_entity, "validation_failed", e.what(),
                           details);
          throw ApiError(http::status::unprocessable_entity, e.code(), e.what(), details);
        }
        const Eigen::Isometry3d T_camera_model = r.T_target_source.inverse();
        json warnings = json::array();
        for (const auto& w : registration::acceptance_warnings(r)) warnings.push_back(w);
        const json result = {
            {"T_camera_model", rigid_to_json(T_camera_model)},
            {"T_base_camera", rigid_to_json(T_base_camera)},
            {"T_base_model", rigid_to_json(T_base_camera * T_camera_model)},
            {"fitness", r.fitness},
            {"rmse_mm", r.rmse_mm},
            {"inlier_mm", o.inlier_mm},
            {"tre_mm", r.tre_mm},
            {"tre_point_mm", {r.tre_point_mm.x(), r.tre_point_mm.y(), r.tre_point_mm.z()}},
            {"tre_parts_mm", {{"covariance", r.tre_covariance_mm}, {"restarts", r.tre_spread_mm}}},
            {"coarse_method", r.coarse_method},
            {"coarse_fitness", r.coarse_fitness},
            {"landmark_rmse_mm", r.landmark_rmse_mm < 0 ? json(nullptr) : json(r.landmark_rmse_mm)},
            {"fine_method", r.fine_method},
            {"converged", r.converged},
            {"fine_stage",
             {{"iterations", r.fine_iterations},
              {"starts", r.fine_starts},
              {"basin_probes", r.basin_probes}}},
            {"observability", r.observability},
            {"degenerate", r.degenerate},
            {"acceptable", warnings.empty()},
            {"warnings", warnings},
            {"points",
             {{"cloud", r.source_points},
              {"model", r.target_points},
              {"fine_cloud", r.fine_source_points},
              {"fine_model", r.fine_target_points}}},
            {"time_ms", {{"coarse", r.coarse_ms}, {"fine", r.fine_ms}, {"total", r.total_ms}}}};
        const std::string at = utc_now_iso8601();
        RegistrationRow row;
        row.model_id = model_id;
        row.cloud_hash = cloud_hash;
        row.request = body;
        row.result = result;
        row.created_at = at;
        const int64_t id = s.catalog.add_registration(row, ctx.token_id());
        s.record(ctx, "registration.create", "registration/" + std::to_string(id),
                 {{"model_id", model_id}, {"fitness", r.fitness}, {"tre_mm", r.tre_mm}});
        row.id = id;
        return ctx.reply(http::status::created, registration_json(row));
      });

  auto load = [&s](int64_t id) {
    auto row = s.catalog.registration(id);
    if (!row)
      throw ApiError(http::status::not_found, "not_found", "no registration " + std::to_string(id),
                     {{"id", id}});
    return registration_json(*row);
  };
  router.add(http::verb::get, "/api/v1/registrations/{id}", auth::Role::kViewer,
             [load](RequestContext& ctx) {
               return ctx.reply(http::status::ok, load(ctx.param_id("id")));
             });
  router.add(http::verb::get, "/api/v1/registrations", auth::Role::kViewer,
             [&s](RequestContext& ctx) {
               json items = json::array();
               for (const auto& r : s.catalog.registrations(100))
                 items.push_back(registration_json(r));
               return ctx.reply(http::status::ok, {{"items", items}});
             });

  router.add(
      http::verb::post, "/api/v1/hand-eye", auth::Role::kOperator, [&s](RequestContext& ctx) {
        const json& body = ctx.json_body();
        for (const auto& [key, value] : body.items())
          if (key != "mode" && key != "pairs" && key != "method" && key != "check_method")
            invalid(key, "unknown field");
        const std::string mode = body.value("mode", std::string("eye_to_hand"));
        if (mode != "eye_in_hand" && mode != "eye_to_hand")
          invalid("mode", "must be \"eye_in_hand\" or \"eye_to_hand\"");
        if (!body.contains("pairs") || !body["pairs"].is_array())
          invalid("pairs", "is required: [{\"T_base_flange\": 4x4, \"T_camera_target\": 4x4}, …]");
        std::vector<registration::HandEyePair> pairs;
        for (size_t i = 0; i < body["pairs"].size(); ++i) {
          const json& p = body["pairs"][i];
          const std::string f = "pairs[" + std::to_string(i) + "]";
          if (!p.is_object()) invalid(f, "must be an object");
          pairs.push_back(
              {rigid_from_json(p.value("T_base_flange", json()), f + ".T_base_flange"),
               rigid_from_json(p.value("T_camera_target", json()), f + ".T_camera_target")});
        }
        registration::HandEyeResult r;
        try {
          r = registration::calibrate_hand_eye(pairs, mode == "eye_in_hand",
                                               body.value("method", std::string("park")),
                                               body.value("check_method", std::string("tsai")));
        } catch (const registration::RegistrationError& e) {
          throw ApiError(http::status::unprocessable_entity, "validation_failed", e.what(),
                         e.details());
        }
        const json out = {
            {"mode", mode},
            {mode == "eye_in_hand" ? "T_flange_camera" : "T_base_camera", rigid_to_json(r.T)},
            {"method", r.method},
            {"check",
             {{"method", r.check_method},
              {"rotation_deg", r.disagreement_deg},
              {"translation_mm", r.disagreement_mm}}},
            {"agree", r.agree},
            {"residual",
             {{"rotation_deg", r.residual_rotation_deg},
              {"translation_mm", r.residual_translation_mm}}},
            {"pairs", pairs.size()}};
        s.record(ctx, "hand_eye.calibrate", "cell", {{"mode", mode}, {"agree", r.agree}});
        return ctx.reply(http::status::ok, out);
      });
}

}  // namespace cranio::server
