// The JSON API of `quadmotion serve` (apps/quadmotion/server): every route against the
// library's own answers on a small synthetic database, the error contract (status code and
// one-line message), the HTTP layer's safety (static paths, 413, methods, read-only) over a
// real loopback socket, and a mutation test of the parameter parsing.
#include "server/api.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "quadmotion/database.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/synth.hpp"
#include "server/http_server.hpp"
#include "server/params.hpp"
#include "test_support.hpp"

namespace quadmotion::server {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// Two horses x walk, trot x one trial x 4 s at 60 Hz (8 trials, 1,920 frames): two subjects,
// so the recognition gate has a subject to leave out.
const fs::path& small_db() {
  static const fs::path path = [] {
    const fs::path dir = quadmotion::testing::temp_dir("server-db");
    synth::SynthOptions o;
    o.horses = 2;
    o.trials = 2;
    o.seconds = 4;
    o.fps = 60;
    synth::create_database(o, dir / "small.qmdb", true, false);
    return dir / "small.qmdb";
  }();
  return path;
}

const Api& api() {
  static const Api a([] {
    ApiOptions o;
    o.database = small_db();
    o.max_body_bytes = 1 << 20;
    return o;
  }());
  return a;
}

ApiResponse get(const std::string& path, const std::string& query = "") {
  ApiRequest r;
  r.path = path;
  r.query = query;
  return api().handle(r);
}

ApiResponse post(const std::string& path, const std::string& query, const std::string& body) {
  ApiRequest r;
  r.method = "POST";
  r.path = path;
  r.query = query;
  r.body = body;
  return api().handle(r);
}

json body(const ApiResponse& r) { return json::parse(r.body); }

// Every error is JSON with the same status inside and a "quadmotion:" one-line message.
void expect_error(const ApiResponse& r, int status, const std::string& needle) {
  EXPECT_EQ(r.status, status) << r.body;
  const json j = body(r);
  EXPECT_EQ(j["status"], status);
  const std::string msg = j["error"];
  EXPECT_EQ(msg.rfind("quadmotion:", 0), 0u) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_NE(msg.find(needle), std::string::npos) << msg;
}

TEST(ServerApi, TrialsListAndFilter) {
  const json all = body(get("/api/trials"));
  ASSERT_EQ(all["count"], 8);
  const json walk = body(get("/api/trials", "label=walk"));
  EXPECT_EQ(walk["count"], 4);
  for (const auto& t : walk["trials"]) EXPECT_EQ(t["label"], "walk");
  const json one =
      body(get("/api/trials", "label=trot&subject=" + all["trials"][0]["subject"].get<std::string>()));
  EXPECT_EQ(one["count"], 2);
  expect_error(get("/api/trials", "lable=walk"), 400, "unknown parameter 'lable'");
}

TEST(ServerApi, TrialMetadataFramesAndEdges) {
  const Database db = Database::open(small_db(), true);
  const TrialInfo info = db.trials().at(3);
  const Motion m = db.load(info.id);
  const json meta = body(get("/api/trials/" + std::to_string(info.id)));
  EXPECT_EQ(meta["name"], info.name);
  EXPECT_EQ(meta["frames"], info.frames);
  EXPECT_EQ(meta["markers"].size(), m.markers.size());
  EXPECT_EQ(meta["markerset"]["name"], "horse14");
  EXPECT_EQ(meta["markerset"]["roles"]["Withers"], "root");
  EXPECT_FALSE(meta["edges"].empty());
  for (const auto& e : meta["edges"]) {
    EXPECT_LT(e[0].get<int>(), m.num_markers());
    EXPECT_LT(e[1].get<int>(), m.num_markers());
  }
  // By name too.
  EXPECT_EQ(body(get("/api/trials/" + info.name))["id"], info.id);

  // Binary frames are the stored floats, byte for byte.
  const ApiResponse bin = get("/api/trials/" + std::to_string(info.id) + "/frames", "format=f32");
  ASSERT_EQ(bin.status, 200);
  ASSERT_EQ(bin.body.size(), m.xyz.size() * sizeof(float));
  EXPECT_EQ(std::memcmp(bin.body.data(), m.xyz.data(), bin.body.size()), 0);
  // JSON frames, a range.
  const json js = body(get("/api/trials/" + std::to_string(info.id) + "/frames", "first=10&last=12"));
  ASSERT_EQ(js["frames"].size(), 3u);
  EXPECT_FLOAT_EQ(js["frames"][1][4].get<float>(), m.at(11, 1)[1]);
  // Resampled to 30 Hz: 4 s at 60 Hz -> floor(239 * 30 / 60) + 1 = 120 frames.
  const json rs = body(get("/api/trials/" + std::to_string(info.id) + "/frames", "fps=30"));
  EXPECT_EQ(rs["fps"], 30.0);
  EXPECT_EQ(rs["frames"].size(), 120u);
  expect_error(get("/api/trials/" + std::to_string(info.id) + "/frames", "first=5&last=2"), 400, "'last'");
  expect_error(get("/api/trials/" + std::to_string(info.id) + "/frames", "format=xml"), 400, "json, f32");
  expect_error(get("/api/trials/99999"), 404, "no trial '99999'");
}

TEST(ServerApi, CyclesDetected) {
  const json c = body(get("/api/trials/1/cycles"));
  ASSERT_EQ(c["detected"]["hooves"].size(), 4u);
  // 4 s of walk or trot at about 1 stride/s: at least two strikes per hoof.
  for (const auto& h : c["detected"]["hooves"]) EXPECT_GE(h["strikes"].size(), 2u) << h["hoof"];
  EXPECT_FALSE(c["stored"].empty());  // the synthetic ground truth is stored with the trials
}

TEST(ServerApi, PoseSearchEqualsLibrary) {
  const Database db = Database::open(small_db(), true);
  const features::FeatureDatabase fdb = features::build_feature_database(db, {});
  const index::KnnIndex idx(fdb.values().data(), fdb.rows(), fdb.dim());
  const int ti = 2;
  const int64_t frame = 77;
  const auto& t = fdb.trials[ti];
  const auto expected = retrieval::search_pose(fdb, idx, fdb.row(fdb.row_of(ti, frame)), 12);
  const json j = body(get("/api/search/pose", "trial=" + std::to_string(t.id) + "&frame=77&k=12"));
  ASSERT_EQ(j["neighbours"].size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(j["neighbours"][i]["trial_id"], expected[i].trial);
    EXPECT_EQ(j["neighbours"][i]["frame"], expected[i].frame);
    EXPECT_EQ(j["neighbours"][i]["distance"].get<float>(), expected[i].distance);
  }
  EXPECT_EQ(j["neighbours"][0]["distance"], 0.0);  // exclude=none: the frame finds itself
  // The ghost of the frame itself lies on the frame.
  const Motion m = db.load(t.id);
  const json& ghost = j["neighbours"][0]["ghost"];
  ASSERT_EQ(ghost.size(), m.markers.size() * 3);
  for (size_t i = 0; i < ghost.size(); ++i) EXPECT_NEAR(ghost[i].get<float>(), m.frame(frame)[i], 1e-2);

  const json ex =
      body(get("/api/search/pose", "trial=" + std::to_string(t.id) + "&frame=77&k=12&exclude=same-trial"));
  for (const auto& n : ex["neighbours"]) EXPECT_NE(n["trial_id"], t.id);

  // A posted feature vector gives the same answer as the frame it came from.
  json feature = json::array();
  for (int d = 0; d < fdb.dim(); ++d) feature.push_back(fdb.row(fdb.row_of(ti, frame))[d]);
  const json pj = body(post("/api/search/pose", "", json{{"feature", feature}, {"k", 12}}.dump()));
  for (size_t i = 0; i < expected.size(); ++i)
    EXPECT_EQ(pj["neighbours"][i]["distance"].get<float>(), expected[i].distance);
  // Posted markers: the raw frame of the trial.
  json markers = json::object();
  for (int mk = 0; mk < m.num_markers(); ++mk)
    markers[m.markers[mk]] = {m.at(frame, mk)[0], m.at(frame, mk)[1], m.at(frame, mk)[2]};
  const json pm = body(post("/api/search/pose", "", json{{"markers", markers}, {"k", 3}}.dump()));
  EXPECT_EQ(pm["neighbours"][0]["trial_id"], t.id);
  EXPECT_EQ(pm["neighbours"][0]["frame"], frame);
  EXPECT_LT(pm["neighbours"][0]["distance"].get<double>(), 1e-2);

  expect_error(post("/api/search/pose", "", "{\"feature\": [1, 2]"), 400, "not valid JSON");
  expect_error(post("/api/search/pose", "", "{\"feature\": [1, 2]}"), 400, "15 numbers");
  expect_error(post("/api/search/pose", "", "[]"), 400, "JSON object");
  expect_error(get("/api/search/pose", "trial=1&frame=abc"), 400,
               "expected an integer for parameter 'frame'");
  expect_error(get("/api/search/pose", "trial=1&frame=5&k=0"), 400, "'k' must lie in [1, 1024]");
  expect_error(get("/api/search/pose", "trial=1"), 400, "missing parameter 'frame'");
  expect_error(get("/api/search/pose", "trial=1&frame=5&exclude=everything"), 400, "same-subject");
}

TEST(ServerApi, MotionSearchEqualsLibrary) {
  const Database db = Database::open(small_db(), true);
  const features::FeatureDatabase fdb = features::build_feature_database(db, {});
  const index::KnnIndex idx(fdb.values().data(), fdb.rows(), fdb.dim());
  const int ti = 1;
  features::FeatureMatrix q;
  q.layout = fdb.layout();
  q.fps = fdb.trials[ti].fps;
  for (int64_t f = 30; f <= 70; ++f)
    q.values.insert(q.values.end(), fdb.row(fdb.row_of(ti, f)), fdb.row(fdb.row_of(ti, f)) + fdb.dim());
  q.frames = 41;
  q.valid.assign(41, 1);
  retrieval::LngOptions o;
  o.k = 64;
  o.top = 5;
  o.exclude = retrieval::Exclude::kSameTrial;
  const auto expected = retrieval::search_motion(fdb, idx, q, o, retrieval::identity_of(fdb, ti));
  const json j = body(get("/api/search/motion", "trial=" + std::to_string(fdb.trials[ti].id) +
                                                    "&first=30&last=70&k=64&top=5&exclude=same-trial"));
  ASSERT_EQ(j["matches"].size(), expected.matches.size());
  ASSERT_FALSE(expected.matches.empty());
  for (size_t i = 0; i < expected.matches.size(); ++i) {
    EXPECT_EQ(j["matches"][i]["trial_id"], expected.matches[i].trial);
    EXPECT_EQ(j["matches"][i]["start"], expected.matches[i].start);
    EXPECT_EQ(j["matches"][i]["end"], expected.matches[i].end);
    EXPECT_DOUBLE_EQ(j["matches"][i]["cost"].get<double>(), expected.matches[i].cost);
    EXPECT_NE(j["matches"][i]["trial_id"], fdb.trials[ti].id);
    EXPECT_EQ(j["matches"][i]["merged"], expected.matches[i].merged);
    EXPECT_EQ(j["matches"][i]["merged_adjacent"], expected.matches[i].merged_adjacent);
  }
  EXPECT_EQ(j["merge_gap"], o.merge_gap);
  EXPECT_EQ(j["merged"], expected.merged);
  // merge_gap=-1: only overlapping paths merge, as the library with the same option.
  o.merge_gap = -1;
  const auto overlap_only = retrieval::search_motion(fdb, idx, q, o, retrieval::identity_of(fdb, ti));
  const json j1 =
      body(get("/api/search/motion", "trial=" + std::to_string(fdb.trials[ti].id) +
                                         "&first=30&last=70&k=64&top=5&exclude=same-trial&merge_gap=-1"));
  EXPECT_EQ(j1["merged"], overlap_only.merged);
  EXPECT_EQ(j1["matches"].size(), overlap_only.matches.size());
  expect_error(get("/api/search/motion", "trial=1&first=50&last=10"), 400, "'last'");
  expect_error(get("/api/search/motion", "trial=1&first=0&last=10&merge_gap=-2"), 400, "'merge_gap'");
}

TEST(ServerApi, RecognitionOfTrialAndUpload) {
  const json j = body(get("/api/recognize", "trial=1"));
  ASSERT_EQ(j["classes"], json({"trot", "walk"}));
  const std::string truth = body(get("/api/trials/1"))["label"];
  // 4 s at 30 Hz: 120 frames, each with a label and votes; segments cover them in order.
  ASSERT_EQ(j["frames"].size(), 120u);
  int right = 0;
  for (const auto& f : j["frames"]) right += f["label"] == truth ? 1 : 0;
  EXPECT_GE(right, 100) << "LNG voting on a synthetic trial against the other horse";
  int64_t next = 0;
  for (const auto& s : j["segments"]) {
    EXPECT_EQ(s["first"], next);
    next = s["last"].get<int64_t>() + 1;
  }
  EXPECT_EQ(next, 120);
  EXPECT_EQ(j["frames"][60]["source_frame"], 120);  // 30 Hz frame 60 = 60 Hz frame 120

  // The same trial posted as a marker CSV file: the same labels (exclude none finds the
  // trial itself, so every frame is right).
  const Database db = Database::open(small_db(), true);
  const fs::path csv = quadmotion::testing::temp_dir("server-rec") / "query.csv";
  io::write_marker_csv(db.load(1), csv);
  std::ifstream in(csv);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_LT(text.size(), 1u << 20);
  const ApiResponse up = post("/api/recognize", "name=query.csv", text);
  ASSERT_EQ(up.status, 200) << up.body.substr(0, 300);
  const json uj = body(up);
  ASSERT_EQ(uj["frames"].size(), 120u);
  EXPECT_EQ(uj["exclude"], "none");
  int up_right = 0;
  for (const auto& f : uj["frames"]) up_right += f["label"] == truth ? 1 : 0;
  EXPECT_GE(up_right, 115);
  const ApiResponse bad = post("/api/recognize", "name=query.csv", "Frame,Time,HeadX\n1,2\n");
  EXPECT_EQ(bad.status, 400) << bad.body;
  EXPECT_NE(body(bad)["error"].get<std::string>().find("query.csv"), std::string::npos) << bad.body;
}

TEST(ServerApi, ReconstructionOfDeepLabCutFile) {
  const fs::path dlc = quadmotion::testing::shared_path("horse-dlc/CollectedData_lyphardcross.csv");
  if (dlc.empty()) GTEST_SKIP() << "shared data not found: horse-dlc/CollectedData_lyphardcross.csv";
  std::ifstream in(dlc);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_LE(text.size(), 1u << 20) << "fits the test server's upload limit";
  const ApiResponse r = post("/api/reconstruct", "name=CollectedData_lyphardcross.csv", text);
  ASSERT_EQ(r.status, 200) << r.body.substr(0, 300);
  const json j = body(r);
  EXPECT_GT(j["reconstructed"].get<int>(), 0);
  ASSERT_TRUE(j["view"].is_object());
  const double el = j["view"]["elevation"];
  EXPECT_GE(el, -90.0);
  EXPECT_LE(el, 90.0);
  EXPECT_EQ(j["markers"].size(), 14u);  // horse14
  for (const auto& p : j["poses"])
    if (p["valid"]) {
      EXPECT_EQ(p["pose"].size(), 42u);
    }
  EXPECT_EQ(j["track"]["points"].size(), 16u);
  expect_error(post("/api/reconstruct", "name=x.csv", "not,a\ndeeplabcut,file\n"), 400, "x.csv");
}

TEST(ServerApi, RoutesAndMethods) {
  expect_error(get("/api/nothing"), 404, "no route");
  expect_error(post("/api/trials", "", ""), 405, "takes GET");
  expect_error(get("/api/reconstruct"), 405, "takes POST");
  expect_error(post("/api/trials/1/cycles", "", ""), 403, "--writable");
  ApiRequest put;
  put.method = "PUT";
  put.path = "/api/trials";
  expect_error(api().handle(put), 405, "not allowed");
  expect_error(get("/api/trials", "a=%zz"), 400, "percent escape");
  expect_error(post("/api/search/pose", "", std::string((1 << 20) + 1, 'x')), 413, "limit");
}

TEST(ServerParams, StaticPaths) {
  EXPECT_EQ(static_relative_path("/"), "index.html");
  EXPECT_EQ(static_relative_path("/viewer.js"), "viewer.js");
  EXPECT_EQ(static_relative_path("/a/b.css"), "a/b.css");
  for (const char* bad : {"/../etc/passwd", "/a/../../x", "/..", "/./x", "//etc/passwd", "/a//b", "/.hidden",
                          "/a\\..\\b", "/c:/windows", "relative", ""})
    EXPECT_FALSE(static_relative_path(bad)) << bad;
  EXPECT_FALSE(static_relative_path(std::string("/a\0b", 4)));
}

TEST(ServerParams, NumbersAreStrict) {
  EXPECT_EQ(parse_integer("42", "x", 0, 100), 42);
  EXPECT_EQ(parse_integer("-3", "x", -5, 5), -3);
  for (const char* bad : {"", "4 2", "0x10", "1e3", "+", "-", "99999999999999999999", "4.0", " 4"})
    EXPECT_THROW(parse_integer(bad, "x", -1000000, 1000000), HttpError) << bad;
  EXPECT_THROW(parse_integer("101", "x", 0, 100), HttpError);
  EXPECT_DOUBLE_EQ(parse_number("2.5e1", "x", 0, 100), 25.0);
  for (const char* bad : {"nan", "inf", "1e999", "", "1,5", "--1", "0x1p3"})
    EXPECT_THROW(parse_number(bad, "x", -1e300, 1e300), HttpError) << bad;
}

// Mutation test of the parameter parsing: valid requests of every route with bytes flipped,
// inserted and deleted in the path, the query and the body. Every answer must be a JSON
// response with a status the API documents (200, 400, 403, 404, 405, 413, 422), never a 500
// or a crash, and every error keeps the one-line "quadmotion:" message.
TEST(ServerParams, MutatedRequestsGetDocumentedAnswers) {
  const std::vector<ApiRequest> seeds = {
      {"GET", "/api/trials", "label=walk&subject=H1", ""},
      {"GET", "/api/trials/1", "", ""},
      {"GET", "/api/trials/2/frames", "format=f32&first=3&last=40&fps=30", ""},
      {"GET", "/api/trials/3/frames", "format=json&first=0&last=5", ""},
      {"GET", "/api/trials/1/cycles", "hoof=lh", ""},
      {"GET", "/api/search/pose", "trial=2&frame=17&k=5&exclude=same-trial", ""},
      {"POST", "/api/search/pose", "",
       "{\"feature\":[1,2,3,4,5,6,7,8,9,10,11,12,13,14,15],\"k\":4,\"exclude\":\"none\"}"},
      {"POST", "/api/search/pose", "",
       "{\"markers\":{\"Withers\":[0,0,1500],\"Sacrum\":[-900,0,1450]},\"k\":2}"},
      {"GET", "/api/search/motion", "trial=1&first=10&last=30&k=16&top=3&s_max=3&exclude=none", ""},
      {"GET", "/api/recognize", "trial=4&method=knn&k=32&window=5", ""},
      {"POST", "/api/reconstruct", "name=a.csv",
       "scorer,s,s\nbodyparts,nose,nose\ncoords,x,y\nimg0.png,10,20\n"},
  };
  std::mt19937 rng(20261218);
  const std::string alphabet = "=&%?/.-+019aAzZ\"{}[],:\\ \x01\xff";
  auto mutate = [&](std::string s) {
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = s.empty() ? 0 : rng() % (s.size() + 1);
      const char c = alphabet[rng() % alphabet.size()];
      switch (rng() % 3) {
        case 0:
          s.insert(s.begin() + static_cast<std::ptrdiff_t>(pos), c);
          break;
        case 1:
          if (pos < s.size()) s.erase(pos, 1);
          break;
        default:
          if (pos < s.size()) s[pos] = c;
          break;
      }
    }
    return s;
  };
  std::map<int, int> statuses;
  for (int i = 0; i < 3000; ++i) {
    ApiRequest r = seeds[static_cast<size_t>(i) % seeds.size()];
    switch (rng() % 3) {
      case 0:
        r.path = mutate(r.path);
        break;
      case 1:
        r.query = mutate(r.query);
        break;
      default:
        r.body = mutate(r.body);
        break;
    }
    const ApiResponse a = api().handle(r);
    ++statuses[a.status];
    ASSERT_TRUE(a.status == 200 || a.status == 400 || a.status == 403 || a.status == 404 || a.status == 405 ||
                a.status == 413 || a.status == 422)
        << a.status << " for " << r.method << " " << r.path << "?" << r.query << " body " << r.body << ": "
        << a.body;
    if (a.status != 200) {
      const json j = json::parse(a.body);
      const std::string msg = j.at("error");
      ASSERT_EQ(msg.rfind("quadmotion:", 0), 0u) << msg;
    }
  }
  EXPECT_GT(statuses[200], 100);  // many mutations stay valid (a digit for a digit)
  EXPECT_GT(statuses[400], 100);
}

// ---- over a real loopback socket ----

struct LiveServer {
  fs::path viewer = quadmotion::testing::temp_dir("server-viewer");
  std::unique_ptr<HttpServer> http;
  std::thread thread;
  LiveServer() {
    std::ofstream(viewer / "index.html") << "<!doctype html><title>quadmotion</title>";
    std::ofstream(viewer / "viewer.js") << "console.log(1)";
    HttpOptions o;
    o.port = 0;
    o.viewer_dir = viewer;
    o.max_body_bytes = 64 * 1024;
    o.threads = 4;
    http = std::make_unique<HttpServer>(api(), o);
    http->bind();
    thread = std::thread([this] { http->run(); });
  }
  ~LiveServer() {
    http->stop();
    thread.join();
  }
};

TEST(ServerHttp, StaticFilesStayInsideTheViewer) {
  // A file beside the viewer folder that a traversal would reach.
  std::ofstream(fs::path(quadmotion::testing::temp_dir("server-secret")) / "secret.txt")
      << "TOP-SECRET-CONTENT-42";
  LiveServer s;
  httplib::Client c("127.0.0.1", s.http->port());
  auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("quadmotion"), std::string::npos);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(c.Get("/viewer.js")->status, 200);
  for (const char* bad : {"/../quadmotion-test-server-secret/secret.txt", "/%2e%2e/%2e%2e/etc/passwd",
                          "/..%2f..%2fetc%2fpasswd", "/%2E%2E%5C%2E%2E%5Cetc", "/.%2e/x", "//etc/passwd"}) {
    auto b = c.Get(bad);
    ASSERT_TRUE(b) << bad;
    EXPECT_TRUE(b->status == 400 || b->status == 404) << bad << " -> " << b->status;
    EXPECT_EQ(b->body.find("TOP-SECRET-CONTENT-42"), std::string::npos);
    EXPECT_EQ(b->body.find("root:"), std::string::npos);
  }
  EXPECT_EQ(c.Get("/nothing.js")->status, 404);
  // The API through HTTP: JSON errors with their codes.
  auto e = c.Get("/api/trials?k=%zz");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->status, 400);
  EXPECT_EQ(json::parse(e->body)["status"], 400);
  auto big = c.Post("/api/search/pose", std::string(200000, ' '), "application/json");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);
  EXPECT_NE(json::parse(big->body)["error"].get<std::string>().find("limit"), std::string::npos);
  auto del = c.Delete("/api/trials/1");
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 405);
  // Binary frames arrive intact.
  auto f = c.Get("/api/trials/1/frames?format=f32");
  ASSERT_TRUE(f);
  EXPECT_EQ(f->status, 200);
  EXPECT_EQ(f->get_header_value("X-Quadmotion-Frames"), "240");
}

TEST(ServerHttp, WritableStoresCycles) {
  const fs::path dir = quadmotion::testing::temp_dir("server-writable");
  fs::copy_file(small_db(), dir / "w.qmdb");
  ApiOptions o;
  o.database = dir / "w.qmdb";
  o.writable = true;
  const Api w(o);
  ApiRequest r;
  r.method = "POST";
  r.path = "/api/trials/1/cycles";
  const ApiResponse a = w.handle(r);
  ASSERT_EQ(a.status, 200) << a.body;
  const Database db = Database::open(dir / "w.qmdb", true);
  bool stored = false;
  for (const auto& an : db.annotations(1, "cycle")) stored = stored || an.source == "cycles";
  EXPECT_TRUE(stored);
}

}  // namespace
}  // namespace quadmotion::server
