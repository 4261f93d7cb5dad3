// h2r-console's core: real people in the human's place. Each browser that joins becomes a
// participant session (a random token, a participant id entered or assigned, that participant's
// episodes); the core walks each episode through the page's phases, validates every message a
// browser sends, and says what to publish on the bus and what to send to each browser. No DDS,
// no sockets, no clock (times come in as arguments), no globals: the web server and the bus are
// main.cpp's.
//
// Reads:  EpisodeStatus (paused, phase), WorldState (the objects the person may point at),
//         CameraImage (observer: which browsers get the frame), CorrectionCommand (what the
//         robot understood, or its question), EpisodeOutcome, ServiceHeartbeat (simulators).
// Writes: EpisodeRequest (when the participant starts an episode), Interruption (Stop),
//         Reminder (the person's words), HumanAnnotation (where the mistake is: scoring only),
//         TrustReport (before, after).
//
// Page phases of one episode: briefing -> watching -> stopped -> sent -> understood | asked
// (-> sent again) -> outcome -> done. Trust before is asked once the person has stopped the
// robot (they have seen the mistake), or with the outcome when they never stopped it; trust
// after once the outcome has shown.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "interruption.h"
#include "messages.h"
#include "participant/console_plan.h"
#include "sim/episode.h"

namespace h2r::console {

struct Config {
  std::string access_code;            // participants: empty = none asked (loopback)
  std::string monitor_code;           // the researcher's page: empty = none asked
  size_t max_message_bytes = 8192;    // a client message longer than this is refused
  size_t max_text_chars = 600;        // a reminder longer than this (UTF-8 bytes) is refused
  double rate_per_s = 20;             // client messages per second, sustained ...
  double rate_burst = 40;             // ... and in a burst (token bucket)
  uint32_t grid_cols = 8;             // HumanAnnotation grid of the robot camera
  uint32_t grid_rows = 8;
  std::string language = "en";        // Reminder.language when the page does not say
};

// The study's plan (participant/console_plan.h), shared with `h2r study --console`.
using participant::PlanFromJson;
using participant::PlanToJson;
using participant::Slot;
using participant::ValidParticipantId;

// What one call produced: messages to publish, in this order, and what to tell browsers.
struct Outbox {
  std::vector<EpisodeRequest> requests;
  std::vector<Interruption> interruptions;
  std::vector<Reminder> reminders;  // published_wall_ns to be stamped at the edge
  std::vector<HumanAnnotation> annotations;
  std::vector<TrustReport> trust;
  std::vector<std::pair<uint64_t, std::string>> to_client;  // connection, JSON text
  std::vector<uint64_t> close;                              // connections to close
  std::vector<std::string> log;                             // lines for the service's log
};

// Why a client message was refused; counted per reason (Refused()).
enum class Refusal {
  kTooLarge, kRate, kNotJson, kBadField, kUnknownType, kNotJoined, kAccessCode, kBadToken,
  kForeignToken, kNotYourEpisode, kWrongPhase, kNameTaken, kStudyFull, kTextTooLong,
  kEmptyText, kBinary, kOrigin
};
std::string_view Name(Refusal r);
inline constexpr int kNumRefusals = 17;

// The robot's understanding in the person's words: "I will take the red mug instead.".
std::string UnderstoodText(const Correction& correction, const sim::Layout& layout);
// Its question back when it holds: "Which one: the yellow mug or the red mug?".
std::string QuestionText(const CorrectionCommand& command, const sim::Layout& layout);

// True when a browser's Origin header names the host it connected to (same origin), or is
// absent (not a browser). `host` is the request's Host header ("127.0.0.1:8080").
bool OriginAllowed(std::string_view origin, std::string_view host);

class ConsoleCore final {
 public:
  // `seed` draws session tokens (the edge passes a random device's value).
  ConsoleCore(Config config, std::string study_id, std::vector<Slot> slots, uint64_t seed);

  // --- browsers -----------------------------------------------------------------------------
  void OnConnect(uint64_t conn, bool monitor, int64_t now_ns);
  void OnText(uint64_t conn, std::string_view text, int64_t now_ns, Outbox& out);
  void OnDisconnect(uint64_t conn, int64_t now_ns, Outbox& out);
  // The edge refused something at the transport (a binary frame, a message over the
  // WebSocket's size limit, a bad Origin): counted and logged like the rest.
  void Refuse(uint64_t conn, Refusal why, std::string_view detail, Outbox& out);

  // --- the bus ------------------------------------------------------------------------------
  void OnStatus(const EpisodeStatus& status, Outbox& out);
  void OnWorld(const WorldState& world);
  // An observer frame arrived: returns the browsers to send it to (the episode's participant,
  // when watching it); remembers it as the newest frame of the episode.
  std::vector<uint64_t> OnFrame(const CameraImage& image);
  void OnCorrection(const CorrectionCommand& command, Outbox& out);
  void OnOutcome(const EpisodeOutcome& outcome, Outbox& out);
  void OnHeartbeat(const ServiceHeartbeat& heartbeat, int64_t now_ns);

  // --- the researcher -----------------------------------------------------------------------
  // Every episode with its participant, phase and outcome; the study's progress; the refusal
  // counters.
  nlohmann::json MonitorJson() const;
  // participant,scenario,case,phase,level: the trust reports published so far.
  std::string TrustCsv() const;
  bool MonitorCodeOk(std::string_view code) const;

  // Counters of refused client messages, by reason.
  uint64_t Refused(Refusal why) const { return refused_[static_cast<int>(why)]; }
  uint64_t refused_total() const;
  size_t sessions() const { return sessions_.size(); }
  // Episodes whose trust-after report went out.
  size_t episodes_done() const;
  size_t episodes_total() const;

 private:
  enum class Phase { kBriefing, kWatching, kStopped, kSent, kUnderstood, kAsked, kOutcome, kDone };
  static std::string_view PhaseName(Phase p);
  struct Episode {
    EpisodeRequest request;
    int slot = -1;
    Phase phase = Phase::kBriefing;
    std::optional<sim::Layout> layout;  // from the request: the briefing and the words
    std::string briefing;
    bool paused = false;                // the simulator says the arm is paused
    int64_t newest_frame_sim_ns = -1;
    uint64_t newest_frame_seq = 0;
    std::map<int64_t, uint64_t> frames;  // recent observer frames: sim time -> world seq
    int64_t stop_sim_ns = -1;           // the frame the person saw when they stopped it
    int64_t stop_wall_ns = 0;
    int64_t started_wall_ns = 0;
    int64_t mistake_seen_sim_ns = -1;   // when the mistake showed (scene truth)
    std::vector<ObjectInfo> objects;    // newest world: what the person may point at
    std::vector<PlaceInfo> places;
    RobotPlan plan;
    std::optional<std::pair<double, double>> click;  // normalised (u, v) on the observer image
    std::vector<std::string> words;     // every reminder the person sent
    std::string understood;             // the robot's answer in words
    std::string question;
    std::optional<int> trust_before, trust_after;
    std::optional<EpisodeOutcome> outcome;
    std::string simulator;
  };
  struct Session {
    uint64_t conn = 0;
    bool monitor = false;
    bool joined = false;
    std::string token;
    int slot = -1;
    double tokens = 0;                  // rate limit bucket
    int64_t refill_ns = 0;
  };
  struct Participant {                  // one slot's person
    std::string id;
    std::string token;                  // valid while a session holds it (reconnects)
    uint64_t conn = 0;                  // 0: not connected
    size_t current = 0;                 // index of the episode on the page
  };

  bool Take(Session& s, int64_t now_ns);  // rate limit
  void Hello(Session& s, const nlohmann::json& m, int64_t now_ns, Outbox& out);
  void Reject(Session& s, Refusal why, std::string detail, Outbox& out);
  Episode* Owned(Session& s, const nlohmann::json& m, Outbox& out);
  void SendState(int slot, Outbox& out);
  nlohmann::json EpisodeView(const Episode& e) const;
  std::string NewToken();
  std::string PickSimulator();
  void PublishTrust(Episode& e, TrustPhase phase, int level, Outbox& out);
  void Advance(Participant& p, int slot);
  HumanAnnotation Annotation(const Episode& e, double reaction_time_s) const;

  Config config_;
  std::string study_id_;
  std::vector<Slot> slots_;
  std::vector<Participant> people_;
  std::map<std::string, Episode> episodes_;  // by id (the slot's ids, renamed on join)
  std::map<uint64_t, Session> sessions_;
  std::map<std::string, int64_t> simulators_;  // live simulator instances, last heard
  std::map<std::string, int> simulator_load_;
  std::mt19937_64 rng_;
  uint64_t refused_[kNumRefusals] = {};
  std::vector<TrustReport> trust_log_;
  // Numbers every state sent: the web thread and the bus thread both send, so a page may get
  // two in the other order; it keeps the newest.
  uint64_t state_seq_ = 0;
};

}  // namespace h2r::console
