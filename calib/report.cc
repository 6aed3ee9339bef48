#include "calib/report.h"

#include <chrono>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

std::string Fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

}  // namespace

PeerBaseline RunOpenCvBaseline(const CalibObject& object,
                               const std::vector<FrameObservations>& frames,
                               const CalibrationResult& result, const Intrinsics& sensor) {
  PeerBaseline b;
  // The same inliers as ours: the observations our used model did not reject.
  std::set<std::tuple<int, int, int>> outliers;
  for (const auto& r : result.Used().residuals) {
    if (r.outlier) outliers.insert({r.frame_index, static_cast<int>(r.view), r.point_id});
  }
  const auto t0 = std::chrono::steady_clock::now();
  for (int v = 0; v < 2; ++v) {
    const ViewCamera& init = result.dlt_initial[v];
    const bool mirrored = v == 1;
    const double cx = init.intrinsics.cx_px;
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    std::vector<int> frame_ids;
    for (const auto& f : frames) {
      if (f.views[v].size() < 6) continue;
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> p;
      for (const auto& pt : f.views[v]) {
        if (outliers.count({f.frame_index, v, pt.point_id})) continue;
        const Eigen::Vector3d& x = object.Point(pt.point_id);
        o.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()),
                       static_cast<float>(x.z()));
        const double u = mirrored ? 2 * cx - pt.pixel_px.x() : pt.pixel_px.x();
        p.emplace_back(static_cast<float>(u), static_cast<float>(pt.pixel_px.y()));
      }
      obj.push_back(o);
      img.push_back(p);
      frame_ids.push_back(f.frame_index);
    }
    // cv::calibrateCamera starts each frame's pose with its own linear estimate (the one
    // cv::solvePnP's SOLVEPNP_ITERATIVE uses), which fails on some frames of a few points on
    // two planes (on the synthetic sequence, 12 corners on two faces: the whole fit then
    // ends above 100 px RMS). Such frames are left out of the baseline and counted.
    {
      const cv::Matx33d k0(init.intrinsics.fx_px, 0, cx, 0, init.intrinsics.fy_px,
                           init.intrinsics.cy_px, 0, 0, 1);
      size_t keep = 0;
      for (size_t i = 0; i < obj.size(); ++i) {
        cv::Mat rvec, tvec;
        bool ok = false;
        try {
          ok = cv::solvePnP(obj[i], img[i], k0, cv::noArray(), rvec, tvec, false,
                            cv::SOLVEPNP_ITERATIVE);
        } catch (const cv::Exception&) {
          ok = false;
        }
        double se = 0;
        if (ok) {
          std::vector<cv::Point2f> back;
          cv::projectPoints(obj[i], rvec, tvec, k0, cv::noArray(), back);
          for (size_t j = 0; j < back.size(); ++j) {
            const cv::Point2f d = back[j] - img[i][j];
            se += d.dot(d);
          }
        }
        if (!ok || std::sqrt(se / static_cast<double>(obj[i].size())) > 5.0) {
          b.frames_left_out[v].push_back(frame_ids[i]);
          continue;
        }
        obj[keep] = obj[i];
        img[keep] = img[i];
        ++keep;
      }
      obj.resize(keep);
      img.resize(keep);
    }
    if (obj.size() < 2) {
      b.message = std::string(ViewName(static_cast<View>(v))) + " view: fewer than 2 frames";
      return b;
    }
    // From the linear DLT's intrinsics, as a user would start it; if OpenCV's
    // Levenberg-Marquardt fails or diverges from there (an RMS over 10 times ours), again
    // from our fitted camera, so that the two minima can still be compared. The report
    // says which start gave the figures.
    const double ours = result.Used().rms_px[v];
    auto run = [&](const Intrinsics& start, double& rms, double& fx, std::string& why) {
      const double ccx = mirrored ? 2 * cx - start.cx_px : start.cx_px;
      cv::Matx33d k(start.fx_px, 0, ccx, 0, start.fy_px, start.cy_px, 0, 0, 1);
      cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
      dist.at<double>(0) = start.k1;
      dist.at<double>(1) = start.k2;
      dist.at<double>(2) = start.p1;  // x -> -x keeps p1 and turns p2's sign
      dist.at<double>(3) = mirrored ? -start.p2 : start.p2;
      std::vector<cv::Mat> rvecs, tvecs;
      try {
        rms = cv::calibrateCamera(
            obj, img, cv::Size(sensor.width_px, sensor.height_px), k, dist, rvecs, tvecs,
            cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
      } catch (const cv::Exception& e) {
        why = e.what();
        return false;
      }
      fx = k(0, 0);
      if (!(rms <= 10 * ours)) {
        why = "ended at " + Fmt("%.3f", rms) + " px RMS";
        return false;
      }
      return true;
    };
    std::string why;
    const std::string view_name = ViewName(static_cast<View>(v));
    if (!run(init.intrinsics, b.rms_px[v], b.fx_px[v], why)) {
      b.start[v] = "from the linear guess it failed (" + why + "); from our fitted camera";
      std::string why2;
      if (!run(result.Used().cameras[v].intrinsics, b.rms_px[v], b.fx_px[v], why2)) {
        b.message = view_name + " view: cv::calibrateCamera failed from the linear guess (" + why +
                    ") and from our fitted camera (" + why2 + ")";
        return b;
      }
    } else {
      b.start[v] = "from the linear guess";
    }
  }
  b.milliseconds =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  b.ran = true;
  return b;
}

std::string SummaryText(const CalibrationResult& r) {
  std::ostringstream o;
  char line[256];
  for (const ModelFit* fit : {&r.mirror, &r.two_dlt}) {
    int outliers = 0;
    for (const auto& x : fit->residuals) outliers += x.outlier;
    std::snprintf(line, sizeof line,
                  "%-8s RMS front %.4f px (%d points), profile %.4f px (%d points); sigma %.4f "
                  "px; %d parameters; %d outliers\n",
                  fit->name.c_str(), fit->rms_px[0], fit->num_points[0], fit->rms_px[1],
                  fit->num_points[1], fit->sigma_px, fit->num_parameters, outliers);
    o << line;
  }
  std::snprintf(line, sizeof line,
                "mirror plane: %.4f deg to the optical axis (normal +- %.4f deg), offset %.3f "
                "mm\n",
                r.mirror_to_axis_deg, r.mirror_normal_sigma_deg, r.mirror_in_cam.offset_mm);
  o << line;
  o << "used: " << r.used << " (" << r.choice_reason << ")\n";
  return o.str();
}

cv::Mat ResidualPicture(const CalibrationResult& result, View view, const ViewRegion& region,
                        const cv::Mat& background, double gain) {
  cv::Mat pic;
  if (!background.empty() && background.cols >= region.x + region.width &&
      background.rows >= region.y + region.height) {
    cv::Mat roi = background(cv::Rect(region.x, region.y, region.width, region.height));
    if (roi.channels() == 1) {
      cv::cvtColor(roi, pic, cv::COLOR_GRAY2BGR);
    } else {
      pic = roi.clone();
    }
    pic.convertTo(pic, -1, 0.35, 0);
  } else {
    pic = cv::Mat(region.height, region.width, CV_8UC3, cv::Scalar(30, 30, 30));
  }
  const ModelFit& fit = result.Used();
  if (gain <= 0) {  // automatic: the view's RMS drawn about 20 px long, a round factor
    const double rms = std::max(fit.rms_px[static_cast<int>(view)], 1e-4);
    gain = 100;
    for (double g : {100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0}) {
      if (g * rms <= 25) gain = g;
    }
    if (rms * 100 > 25) gain = std::max(1.0, std::floor(20 / rms));
  }
  for (const auto& r : fit.residuals) {
    if (r.view != view) continue;
    const cv::Point2d p(r.pixel_px.x() - region.x, r.pixel_px.y() - region.y);
    if (r.outlier) {
      cv::circle(pic, p, 6, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
      continue;
    }
    const cv::Point2d q = p + cv::Point2d(gain * r.residual_px.x(), gain * r.residual_px.y());
    cv::line(pic, p, q, cv::Scalar(80, 255, 80), 1, cv::LINE_AA);
    cv::circle(pic, p, 1, cv::Scalar(255, 255, 255), -1);
  }
  const std::string title = std::string(ViewName(view)) + " view, " + fit.name + " model: RMS " +
                            Fmt("%.4f", fit.rms_px[static_cast<int>(view)]) + " px, residuals x" +
                            Fmt("%.0f", gain) + ", outliers circled red";
  cv::putText(pic, title, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  // Scale bar: 20 px of the picture.
  cv::line(pic, cv::Point(8, 34), cv::Point(28, 34), cv::Scalar(80, 255, 80), 2);
  cv::putText(pic, Fmt("%.3g px", 20 / gain), cv::Point(34, 38), cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return pic;
}

void WriteCalibrationReport(const std::filesystem::path& dir, const CalibrationResult& r,
                            const PeerBaseline& baseline,
                            const std::vector<RejectedPoint>& rejected, const MirrorRig& rig,
                            const cv::Mat& background) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string() + ": cannot create the report folder: " + ec.message());
  std::ostringstream md;
  md << "# Calibration report\n\n```\n" << SummaryText(r) << "```\n\n";
  md << "## Models\n\n| model | view | RMS px | points | parameters used (leverage) | sigma px |\n"
        "|---|---|---|---|---|---|\n";
  for (const ModelFit* fit : {&r.mirror, &r.two_dlt}) {
    for (int v = 0; v < 2; ++v) {
      md << "| " << fit->name << " | " << ViewName(static_cast<View>(v)) << " | "
         << Fmt("%.4f", fit->rms_px[v]) << " | " << fit->num_points[v] << " | "
         << Fmt("%.1f", fit->dof_used[v]) << " | " << Fmt("%.4f", fit->sigma_px) << " |\n";
    }
  }
  md << "\nUsed: **" << r.used << "**. " << r.choice_reason << ".\n\n";
  md << "Mirror plane (camera frame): normal (" << Fmt("%.6f", r.mirror_in_cam.normal.x()) << ", "
     << Fmt("%.6f", r.mirror_in_cam.normal.y()) << ", " << Fmt("%.6f", r.mirror_in_cam.normal.z())
     << "), offset " << Fmt("%.4f", r.mirror_in_cam.offset_mm) << " mm; "
     << Fmt("%.4f", r.mirror_to_axis_deg) << " deg to the optical axis, normal uncertainty "
     << Fmt("%.5f", r.mirror_normal_sigma_deg) << " deg (1 sigma).\n\n";
  md << "Camera (mirror model): fx " << Fmt("%.3f", r.camera.fx_px) << ", fy "
     << Fmt("%.3f", r.camera.fy_px) << ", cx " << Fmt("%.3f", r.camera.cx_px) << ", cy "
     << Fmt("%.3f", r.camera.cy_px) << " px; k1 " << Fmt("%.5f", r.camera.k1) << ", k2 "
     << Fmt("%.5f", r.camera.k2) << ", p1 " << Fmt("%.6f", r.camera.p1) << ", p2 "
     << Fmt("%.6f", r.camera.p2) << ", k3 " << Fmt("%.5f", r.camera.k3) << ".\n\n";
  md << "## Peer baseline: OpenCV calibrateCamera per view\n\n";
  if (baseline.ran) {
    md << "RMS front " << Fmt("%.4f", baseline.rms_px[0]) << " px, profile "
       << Fmt("%.4f", baseline.rms_px[1]) << " px; fx " << Fmt("%.2f", baseline.fx_px[0]) << " / "
       << Fmt("%.2f", baseline.fx_px[1]) << " px; " << Fmt("%.1f", baseline.milliseconds)
       << " ms (front " << baseline.start[0] << ", profile " << baseline.start[1]
       << "). It calibrates each view alone (no mirror, no shared camera).";
    for (int v = 0; v < 2; ++v) {
      if (baseline.frames_left_out[v].empty()) continue;
      md << " " << ViewName(static_cast<View>(v)) << " view: frames";
      for (int f : baseline.frames_left_out[v]) md << " " << f;
      md << " left out (OpenCV's own initial pose failed on them).";
    }
    md << "\n\n";
  } else {
    md << "Not run: " << baseline.message << "\n\n";
  }
  md << "## Outliers (rejected by the fit)\n\n";
  int n_out = 0;
  for (const auto& x : r.Used().residuals) {
    if (!x.outlier) continue;
    ++n_out;
    md << "- frame " << x.frame_index << ", " << ViewName(x.view) << " view, point " << x.point_id
       << ": residual " << Fmt("%.3f", x.residual_px.norm()) << " px\n";
  }
  if (n_out == 0) md << "None.\n";
  md << "\n## Points the detector rejected\n\n";
  std::map<std::string, int> reasons;
  for (const auto& x : rejected) ++reasons[std::string(ViewName(x.view)) + " view: " + x.reason];
  if (reasons.empty()) md << "None.\n";
  for (const auto& [why, n] : reasons) md << "- " << n << " x " << why << "\n";
  md << "\n## Per-point residuals (used model)\n\n| frame | view | point | dx px | dy px | outlier "
        "|\n"
        "|---|---|---|---|---|---|\n";
  for (const auto& x : r.Used().residuals) {
    md << "| " << x.frame_index << " | " << ViewName(x.view) << " | " << x.point_id << " | "
       << Fmt("%.4f", x.residual_px.x()) << " | " << Fmt("%.4f", x.residual_px.y()) << " | "
       << (x.outlier ? "yes" : "") << " |\n";
  }
  md << "\n![front](residuals_front.png) ![profile](residuals_profile.png)\n";
  for (View v : {View::kFront, View::kProfile}) {
    std::vector<uchar> png;
    cv::imencode(".png", ResidualPicture(r, v, rig.Region(v), background), png);
    WriteFileAtomically(dir / (std::string("residuals_") + ViewName(v) + ".png"),
                        std::string(png.begin(), png.end()));
  }
  WriteFileAtomically(dir / "report.md", md.str());
}

}  // namespace artiface::calib
