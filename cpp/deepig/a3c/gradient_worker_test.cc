// The gradient worker computes exactly the trainer's update: pulling parameters,
// Rollout() and applying grads() with the shared Adam reproduces RolloutWorker's
// RunRollout() rollout after rollout (over episode ends), with the same counters.
// Also: gradient clipping, determinism in (seed, index, params), dependence on the
// parameters, and validation of the rollout options.
#include "deepig/a3c/gradient_worker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/a3c/global_network.h"
#include "deepig/a3c/parameter_server.h"
#include "deepig/a3c/rollout_worker.h"
#include "deepig/a3c/test_support.h"

namespace deepig::a3c {
namespace {

using testing::NetOf;

TrainerConfig Small(int robots) {
  TrainerConfig c = testing::TinyConfig(robots, /*size=*/6);
  c.seed = 7;
  return c;
}

double Norm(const std::vector<float>& v) {
  double s = 0.0;
  for (float x : v) s += static_cast<double>(x) * x;
  return std::sqrt(s);
}

double MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0.0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::fabs(double{a[i]} - b[i]));
  return d;
}

// Eigen's vectorised kernels peel loops by the buffers' alignment, so two workers at
// different heap addresses agree to float rounding, not bit for bit.
constexpr double kParamTol = 1e-6;

TEST(GradientWorkerTest, ReproducesTheTrainersUpdates) {
  for (int robots : {1, 2}) {
    SCOPED_TRACE(robots);
    TrainerConfig c = Small(robots);
    c.max_grad_norm = 0.5;  // small enough that clipping is active
    const nn::ActorCriticConfig net = NetOf(c);
    ParameterServer server(net, c.adam, c.seed);
    GlobalNetwork global(nn::ActorCriticLayout(net), server.Params(), c.adam);
    RolloutWorker trainer_worker(c, &global, /*index=*/1);
    GradientWorker worker(c, /*index=*/1);
    std::vector<float> trainer_params(global.num_params());
    for (int i = 0; i < 7; ++i) {
      SCOPED_TRACE(i);
      const int steps = trainer_worker.RunRollout();
      global.CopyParams(trainer_params.data());

      worker.SetParams(server.Params().data());
      const RolloutResult r = worker.Rollout();
      server.Apply(worker.grads().data(), r.agent_steps, r.episodes);

      EXPECT_EQ(r.agent_steps, steps);
      EXPECT_NEAR(r.loss, trainer_worker.last_loss(), 1e-4 * (1.0 + std::fabs(r.loss)));
      EXPECT_LT(MaxAbsDiff(server.Params(), trainer_params), kParamTol);
      EXPECT_EQ(server.updates(), global.updates().load());
      EXPECT_EQ(server.env_steps(), global.env_steps().load());
      EXPECT_EQ(server.episodes(), global.episodes().load());
    }
    // 7 rollouts of 5, 5, 2, 5, 5, 2, 5 steps: two episodes of each unit ended.
    EXPECT_EQ(server.episodes(), 2 * c.units_per_thread);
    EXPECT_EQ(server.env_steps(), 29 * c.units_per_thread * robots);
  }
}

TEST(GradientWorkerTest, RolloutLengthsFollowTmaxAndTheEpisodeEnd) {
  const TrainerConfig c = Small(2);
  ParameterServer server(NetOf(c), c.adam, c.seed);
  GradientWorker worker(c, 0);
  worker.SetParams(server.Params().data());
  const int per_step = c.units_per_thread * c.env.num_robots;
  const int expected_steps[] = {5, 5, 2, 5};
  const int expected_episodes[] = {0, 0, 2, 0};
  for (int i = 0; i < 4; ++i) {
    const RolloutResult r = worker.Rollout();
    EXPECT_EQ(r.agent_steps, expected_steps[i] * per_step) << i;
    EXPECT_EQ(r.episodes, expected_episodes[i]) << i;
    EXPECT_TRUE(std::isfinite(r.loss));
  }
}

TEST(GradientWorkerTest, ClipsTheGradientNorm) {
  TrainerConfig c = Small(2);
  c.max_grad_norm = 1e9;  // no clipping
  ParameterServer server(NetOf(c), c.adam, c.seed);
  GradientWorker free_worker(c, 0);
  free_worker.SetParams(server.Params().data());
  const RolloutResult free_r = free_worker.Rollout();
  ASSERT_GT(free_r.grad_norm, 0.0);
  EXPECT_NEAR(Norm(free_worker.grads()), free_r.grad_norm, 1e-4 * free_r.grad_norm);

  c.max_grad_norm = free_r.grad_norm / 4;
  GradientWorker clipped_worker(c, 0);
  clipped_worker.SetParams(server.Params().data());
  const RolloutResult clipped_r = clipped_worker.Rollout();
  EXPECT_NEAR(clipped_r.grad_norm, free_r.grad_norm, 1e-4 * free_r.grad_norm);
  EXPECT_NEAR(Norm(clipped_worker.grads()), c.max_grad_norm, 1e-4 * c.max_grad_norm);
  // Clipping scales, it does not turn: the clipped gradient is the free one over 4.
  for (size_t i = 0; i < free_worker.grads().size(); i += 997) {
    EXPECT_NEAR(clipped_worker.grads()[i] * 4, free_worker.grads()[i],
                1e-4 * (std::fabs(free_worker.grads()[i]) + 1e-6));
  }
}

TEST(GradientWorkerTest, DeterministicInSeedIndexAndParams) {
  const TrainerConfig c = Small(2);
  ParameterServer server(NetOf(c), c.adam, c.seed);
  const std::vector<float> p = server.Params();
  GradientWorker a(c, 3), b(c, 3), other_index(c, 4), other_params(c, 3);
  std::vector<float> q = p;
  for (size_t i = 0; i < q.size(); i += 7) q[i] += 0.01f;
  a.SetParams(p.data());
  b.SetParams(p.data());
  other_index.SetParams(p.data());
  other_params.SetParams(q.data());
  const RolloutResult ra = a.Rollout(), rb = b.Rollout();
  other_index.Rollout();
  other_params.Rollout();
  EXPECT_EQ(ra.agent_steps, rb.agent_steps);
  EXPECT_NEAR(ra.loss, rb.loss, 1e-5 * (1.0 + std::fabs(ra.loss)));
  const double scale = Norm(a.grads());
  ASSERT_GT(scale, 0.0);
  EXPECT_LT(MaxAbsDiff(a.grads(), b.grads()), 1e-5 * scale);
  EXPECT_GT(MaxAbsDiff(a.grads(), other_index.grads()), 1e-3 * scale);
  EXPECT_GT(MaxAbsDiff(a.grads(), other_params.grads()), 1e-3 * scale);
  EXPECT_EQ(a.params(), p);  // a rollout does not change the local parameters
}

TEST(GradientWorkerTest, TheShieldRemovesTrainingCollisions) {
  // Four robots of an untrained network on a 6 x 6 grid collide; through the collision
  // shield they do not (each has a clear move in these rollouts), and the rollout still
  // yields a gradient.
  int collisions[2] = {0, 0};
  for (int shield = 0; shield < 2; ++shield) {
    TrainerConfig c = Small(4);
    c.shield = shield == 1;
    ParameterServer server(NetOf(c), c.adam, c.seed);
    GradientWorker worker(c, 0);
    worker.SetParams(server.Params().data());
    for (int k = 0; k < 6; ++k) {
      const RolloutResult r = worker.Rollout();
      collisions[shield] += r.collisions;
      EXPECT_GT(Norm(worker.grads()), 0.0);
    }
  }
  EXPECT_GT(collisions[0], 0);
  EXPECT_EQ(collisions[1], 0);
}

// Six rollouts of a fresh worker of `c` (untrained network): the reward sum and the
// agent-steps, checking that no robot collides in any of them.
struct ShieldedRun {
  double reward = 0.0;
  int64_t steps = 0;
};

ShieldedRun SixShieldedRollouts(const TrainerConfig& c) {
  ParameterServer server(NetOf(c), c.adam, c.seed);
  GradientWorker worker(c, 0);
  worker.SetParams(server.Params().data());
  ShieldedRun run;
  for (int k = 0; k < 6; ++k) {
    const RolloutResult r = worker.Rollout();
    EXPECT_EQ(r.collisions, 0);
    run.reward += r.stats.reward;
    run.steps += r.agent_steps;
  }
  return run;
}

TEST(GradientWorkerTest, TheShieldsRuleIsTheConfigs) {
  // Through the positions rule the robots give way to every cell a lower-indexed robot
  // can reach, not only to where it goes: the same worker steps other worlds than under
  // the intent rule (other replacements, so other rewards), and in these rollouts nobody
  // collides under either (each robot has a clear move).
  ShieldedRun run[2];
  for (int rule = 0; rule < 2; ++rule) {
    TrainerConfig c = Small(4);
    c.shield = true;
    c.shield_rule = rule == 1 ? "positions" : "intent";
    run[rule] = SixShieldedRollouts(c);
  }
  EXPECT_NE(run[0].reward, run[1].reward);
}

TEST(GradientWorkerTest, TheShieldPenaltyChangesOnlyTheRewards) {
  // The same worker with shield_penalty 5 steps the same worlds (the penalty draws
  // nothing from the action stream and the parameters stay put), so over six rollouts it
  // sees what the one without sees, except that the robots the shield made give way are
  // paid -5: a lower reward sum.
  ShieldedRun run[2];
  for (int paid = 0; paid < 2; ++paid) {
    TrainerConfig c = Small(4);
    c.shield = true;
    c.shield_penalty = paid == 1 ? 5.0 : 0.0;
    run[paid] = SixShieldedRollouts(c);
  }
  EXPECT_EQ(run[0].steps, run[1].steps);
  // At least one replacement (TheShieldRemovesTrainingCollisions: these rollouts collide
  // without the shield), each lowering the sum by 5 plus what the move would have earned.
  EXPECT_LT(run[1].reward, run[0].reward - 4.0);
}

TEST(GradientWorkerTest, TheAvoidanceTermAddsToTheLossAndNotToTheWorlds) {
  // With avoidance_coef the worker steps the same worlds (the term draws nothing from the
  // action stream), so each rollout's agent-steps, collisions and A3C terms are those of
  // the worker without it; its loss is larger by the term (avoidance.h), which is positive
  // where four robots on a 6 x 6 grid meet, and so the gradient differs.
  TrainerConfig plain = Small(4), avoid = plain;
  avoid.avoidance_coef = 0.5;
  ParameterServer server(NetOf(plain), plain.adam, plain.seed);
  GradientWorker w0(plain, 0), w1(avoid, 0);
  w0.SetParams(server.Params().data());
  w1.SetParams(server.Params().data());
  double term = 0.0, unsafe = 0.0;
  for (int k = 0; k < 6; ++k) {
    SCOPED_TRACE(k);
    const RolloutResult r0 = w0.Rollout(), r1 = w1.Rollout();
    EXPECT_EQ(r0.agent_steps, r1.agent_steps);
    EXPECT_EQ(r0.collisions, r1.collisions);
    EXPECT_EQ(r0.avoidance, 0.0);
    EXPECT_GE(r1.avoidance, 0.0);
    EXPECT_NEAR(r1.loss - r1.avoidance, r0.loss, 1e-4 * std::max(1.0, std::fabs(r0.loss)));
    EXPECT_NEAR(r1.stats.policy_loss, r0.stats.policy_loss, 1e-5);
    // pi's probability on unsafe moves is reported with or without the term.
    EXPECT_NEAR(r1.unsafe_mass, r0.unsafe_mass, 1e-6 * std::max(1.0, r0.unsafe_mass));
    term += r1.avoidance;
    unsafe += r0.unsafe_mass;
    if (r1.avoidance > 0) {
      EXPECT_GT(MaxAbsDiff(w0.grads(), w1.grads()), 1e-7);
    }
  }
  EXPECT_GT(term, 0.0);
  EXPECT_GT(unsafe, 0.0);
  // One robot has no unsafe move.
  GradientWorker alone(Small(1), 0);
  ParameterServer one(NetOf(Small(1)), plain.adam, plain.seed);
  alone.SetParams(one.Params().data());
  EXPECT_EQ(alone.Rollout().unsafe_mass, 0.0);
}

TEST(GradientWorkerTest, TheAvoidanceRuleIsTheConfigs) {
  // The same worlds under either rule (neither draws from the action stream). The moves
  // rule bars only the cells the others go to, a subset of the cells they can reach, so
  // the unsafe mass can only be smaller; the term is also smaller here (it is not implied:
  // a robot-step with no safe move adds nothing under the reachable rule but may add
  // under the moves rule).
  double term[2] = {0, 0}, unsafe[2] = {0, 0};
  int64_t steps[2] = {0, 0};
  for (int rule = 0; rule < 2; ++rule) {
    TrainerConfig c = Small(4);
    c.avoidance_coef = 0.5;
    c.avoidance_rule = rule == 1 ? "moves" : "reachable";
    ParameterServer server(NetOf(c), c.adam, c.seed);
    GradientWorker w(c, 0);
    w.SetParams(server.Params().data());
    for (int k = 0; k < 6; ++k) {
      const RolloutResult r = w.Rollout();
      term[rule] += r.avoidance;
      unsafe[rule] += r.unsafe_mass;
      steps[rule] += r.agent_steps;
    }
  }
  EXPECT_EQ(steps[0], steps[1]);
  EXPECT_GT(term[1], 0.0);
  EXPECT_LT(term[1], term[0]);
  EXPECT_LT(unsafe[1], unsafe[0]);
}

TEST(GradientWorkerTest, TheImitationTermAddsToTheLossAndNotToTheWorlds) {
  // With imitation_coef the teacher breaks its ties with a stream of its own, so the
  // worker steps the same worlds by the same sampled actions as without it; its loss is
  // larger by the term (imitation.h), teacher_prob is pi's mean probability on the
  // teacher's moves, and the gradient differs.
  for (int robots : {1, 2}) {
    SCOPED_TRACE(robots);
    TrainerConfig plain = Small(robots), taught = plain;
    taught.imitation_coef = 0.5;
    ParameterServer server(NetOf(plain), plain.adam, plain.seed);
    GradientWorker w0(plain, 0), w1(taught, 0);
    w0.SetParams(server.Params().data());
    w1.SetParams(server.Params().data());
    for (int k = 0; k < 5; ++k) {
      SCOPED_TRACE(k);
      const RolloutResult r0 = w0.Rollout(), r1 = w1.Rollout();
      EXPECT_EQ(r0.agent_steps, r1.agent_steps);
      EXPECT_EQ(r0.collisions, r1.collisions);
      EXPECT_NEAR(r1.stats.reward, r0.stats.reward, 1e-9);
      EXPECT_EQ(r0.imitation, 0.0);
      EXPECT_EQ(r0.teacher_prob, 0.0);
      // Near the start pi is near uniform: the term is about 0.5 log 4 a robot-step.
      EXPECT_NEAR(r1.imitation / r1.agent_steps, 0.5 * std::log(4.0), 0.05);
      EXPECT_NEAR(r1.teacher_prob / r1.agent_steps, 0.25, 0.02);
      EXPECT_NEAR(r1.loss - r1.imitation, r0.loss, 1e-4 * std::max(1.0, std::fabs(r0.loss)));
      EXPECT_GT(MaxAbsDiff(w0.grads(), w1.grads()), 1e-7);
    }
  }
}

TEST(GradientWorkerTest, TheTeacherValueTermAddsToTheLossAndNotToTheWorlds) {
  // teacher_value_coef alone: the oracle teaches (teacher_prob is measured) without the
  // cross-entropy; the same worlds and sampled actions as without it, a loss larger by
  // the term (>= 0: an expected regret), and another gradient.
  for (int robots : {1, 2}) {
    SCOPED_TRACE(robots);
    TrainerConfig plain = Small(robots), taught = plain;
    taught.teacher_value_coef = 20.0;
    ParameterServer server(NetOf(plain), plain.adam, plain.seed);
    GradientWorker w0(plain, 0), w1(taught, 0);
    w0.SetParams(server.Params().data());
    w1.SetParams(server.Params().data());
    double regret = 0.0;
    for (int k = 0; k < 5; ++k) {
      SCOPED_TRACE(k);
      const RolloutResult r0 = w0.Rollout(), r1 = w1.Rollout();
      EXPECT_EQ(r0.agent_steps, r1.agent_steps);
      EXPECT_EQ(r0.collisions, r1.collisions);
      EXPECT_NEAR(r1.stats.reward, r0.stats.reward, 1e-9);
      EXPECT_GE(r1.imitation, 0.0);
      regret += r1.imitation;
      EXPECT_NEAR(r1.teacher_prob / r1.agent_steps, 0.25, 0.02);
      EXPECT_NEAR(r1.loss - r1.imitation, r0.loss, 1e-4 * std::max(1.0, std::fabs(r0.loss)));
      EXPECT_GT(MaxAbsDiff(w0.grads(), w1.grads()), 1e-7);
    }
    EXPECT_GT(regret, 0.0);
  }
}

TEST(GradientWorkerTest, ThePosteriorTeacherDrawsTheConfiguredFields) {
  // teacher_samples reaches the posterior teacher: naming its default (64) gives the
  // worker of the default config exactly, one field per decision other labels and so
  // another loss and gradient on the same worlds.
  TrainerConfig base = Small(1);
  base.imitation_coef = 1.0;
  base.imitation_teacher = "posterior";
  TrainerConfig named = base, one = base;
  named.teacher_samples = 64;
  one.teacher_samples = 1;
  ParameterServer server(NetOf(base), base.adam, base.seed);
  GradientWorker w0(base, 0), w64(named, 0), w1(one, 0);
  for (GradientWorker* w : {&w0, &w64, &w1}) w->SetParams(server.Params().data());
  double differs = 0.0;
  for (int k = 0; k < 5; ++k) {
    SCOPED_TRACE(k);
    const RolloutResult r0 = w0.Rollout(), r64 = w64.Rollout(), r1 = w1.Rollout();
    EXPECT_EQ(r0.imitation, r64.imitation);
    EXPECT_EQ(MaxAbsDiff(w0.grads(), w64.grads()), 0.0);
    // The same worlds and sampled moves: the teacher's labels change only the loss.
    EXPECT_EQ(r0.collisions, r1.collisions);
    EXPECT_NEAR(r1.stats.reward, r0.stats.reward, 1e-9);
    differs = std::max(differs, std::fabs(r1.imitation - r0.imitation));
  }
  EXPECT_GT(differs, 1e-6);
}

TEST(GradientWorkerTest, TheImitationTermEntersEveryPpoEpoch) {
  TrainerConfig c = Small(1);
  c.epochs = 3;
  c.imitation_coef = 1.0;
  ParameterServer server(NetOf(c), c.adam, c.seed);
  GradientWorker w(c, 0);
  w.SetParams(server.Params().data());
  const RolloutResult first = w.Rollout();
  const RolloutResult again = w.Reepoch();  // the same parameters: the same term
  EXPECT_GT(first.imitation, 0.0);
  EXPECT_NEAR(again.imitation, first.imitation, 1e-5 * first.imitation);
  EXPECT_NEAR(again.teacher_prob, first.teacher_prob, 1e-6 * first.teacher_prob);
}

// A worker of config c (a network size other than the default's, which `other` sets
// back) has c's layout, not the default's, and a rollout gives a finite, non-zero
// gradient of that layout.
void ExpectTheConfigsLayout(const TrainerConfig& c, void (*other)(nn::ActorCriticConfig* net)) {
  GradientWorker worker(c, 0);
  nn::ActorCriticConfig net = NetOf(c);
  const size_t n = nn::ActorCriticLayout(net).num_params();
  ASSERT_EQ(worker.num_params(), n);
  other(&net);
  ASSERT_NE(nn::ActorCriticLayout(net).num_params(), n);
  const RolloutResult r = worker.Rollout();
  EXPECT_GT(r.agent_steps, 0);
  ASSERT_EQ(worker.grads().size(), n);
  double norm = 0;
  for (float g : worker.grads()) norm += static_cast<double>(g) * g;
  EXPECT_GT(norm, 0.0);
  EXPECT_TRUE(std::isfinite(norm));
}

// hidden is the LSTM's size: the worker's network and its gradient have that layout.
TEST(GradientWorkerTest, TheLstmSizeIsTheConfigs) {
  TrainerConfig c = Small(2);
  c.hidden = 12;
  ASSERT_EQ(NetOf(c).hidden, 12);
  ExpectTheConfigsLayout(c, [](nn::ActorCriticConfig* net) { net->hidden = 256; });
}

// channels is the convolutions' filter count: the worker's network has that layout (a
// count the register tiles do not take, so the GEMM kernels run) and a finite gradient.
TEST(GradientWorkerTest, TheFilterCountIsTheConfigs) {
  TrainerConfig c = Small(2);
  c.channels = 48;
  ASSERT_EQ(NetOf(c).channels, 48);
  ExpectTheConfigsLayout(c, [](nn::ActorCriticConfig* net) { net->channels = 32; });
}

TEST(GradientWorkerTest, RejectsBadRolloutOptions) {
  TrainerConfig c = Small(1);
  c.avoidance_rule = "nearest";
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c.avoidance_rule = "moves";
  EXPECT_NO_THROW(GradientWorker(c, 0));
  for (double bad : {-0.1, 101.0, std::nan("")}) {
    c.avoidance_coef = bad;
    EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  }
  c.avoidance_coef = 0.0;
  for (double bad : {-0.1, 101.0, std::nan("")}) {
    c.imitation_coef = bad;
    EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  }
  c.imitation_coef = 0.0;
  c.imitation_teacher = "gp_mi";  // needs GP hyperparameters: not a teacher
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c.imitation_teacher = "meander";  // a teacher other than the default needs the term
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c.imitation_coef = 1.0;
  EXPECT_NO_THROW(GradientWorker(c, 0));
  c.imitation_coef = 0.0;
  c.imitation_teacher = "oracle";
  c.shield_penalty = 1;  // needs the shield
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c.shield = true;
  EXPECT_NO_THROW(GradientWorker(c, 0));
  c.shield_penalty = -1;
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c.shield_penalty = 0;
  c.shield_rule = "positions";
  EXPECT_NO_THROW(GradientWorker(c, 0));
  c.shield_rule = "nearest";  // not a rule
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c = Small(1);
  c.shield_rule = "positions";  // needs the shield
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c = Small(1);
  c.tmax = 0;
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c = Small(1);
  c.units_per_thread = 0;
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c = Small(1);
  c.max_grad_norm = -1;
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c = Small(1);
  c.hyper.gamma = 2;
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  c = Small(1);
  c.env.num_robots = 0;
  EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  for (int bad : {0, kMaxHidden + 1}) {
    c = Small(1);
    c.hidden = bad;
    EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  }
  for (int bad : {0, kMaxChannels + 1}) {
    c = Small(1);
    c.channels = bad;
    EXPECT_THROW(GradientWorker(c, 0), std::invalid_argument);
  }
  // A budget is the trainer's business, not a worker's.
  c = Small(1);
  c.max_seconds = 0;
  c.max_agent_steps = 0;
  EXPECT_NO_THROW(GradientWorker(c, 0));
}

}  // namespace
}  // namespace deepig::a3c

namespace deepig::a3c {
namespace {

// Several epochs: the first epoch (the rollout's own forward) and a re-epoch at unchanged
// parameters (the stored observations replayed from the rollout's first LSTM state) give
// the same gradient, and at ratio 1 it is A3C's gradient for the same rollout. Over
// rollouts 2 and 3 of an episode, so the carried LSTM state matters. With learned
// avoidance (two robots, avoidance_coef 0.5) the term enters both paths and every epoch.
TEST(GradientWorkerTest, ReepochAtTheSameParametersIsTheRolloutsGradient) {
  for (int variant = 0; variant < 3; ++variant) {
    const int robots = variant == 0 ? 1 : 2;
    SCOPED_TRACE(variant);
    TrainerConfig a3c = Small(robots);
    a3c.hyper.gae_lambda = 1.0;
    if (variant == 2) a3c.avoidance_coef = 0.5;
    TrainerConfig ppo = a3c;
    ppo.epochs = 3;
    nn::ActorCritic<float> model(NetOf(a3c));
    std::vector<float> params(model.num_params());
    model.Initialize(3, params.data());
    GradientWorker w_a3c(a3c, 0), w_ppo(ppo, 0);
    w_a3c.SetParams(params.data());
    w_ppo.SetParams(params.data());
    EXPECT_THROW(w_a3c.Reepoch(), std::logic_error);
    double term = 0.0;
    for (int r = 0; r < 3; ++r) {
      const RolloutResult ra = w_a3c.Rollout();
      const RolloutResult rp = w_ppo.Rollout();
      term += ra.avoidance;
      EXPECT_NEAR(rp.avoidance, ra.avoidance, 1e-5 * std::max(1.0, ra.avoidance));
      EXPECT_EQ(ra.agent_steps, rp.agent_steps);
      const std::vector<float> first = w_ppo.grads();
      EXPECT_LT(MaxAbsDiff(first, w_a3c.grads()), 1e-5 * std::max(1.0, Norm(first)));
      const RolloutResult re = w_ppo.Reepoch();
      EXPECT_EQ(re.agent_steps, 0);
      EXPECT_NEAR(re.grad_norm, rp.grad_norm, 1e-6 * std::max(1.0, rp.grad_norm));
      EXPECT_LT(MaxAbsDiff(first, w_ppo.grads()), 1e-6 * std::max(1.0, Norm(first)));
      // A re-epoch from another (wrong) first state would differ: move the parameters and
      // the gradient must change.
      std::vector<float> moved = params;
      for (float& p : moved) p *= 1.01f;
      w_ppo.SetParams(moved.data());
      w_ppo.Reepoch();
      EXPECT_GT(MaxAbsDiff(first, w_ppo.grads()), 1e-7);
      w_ppo.SetParams(params.data());
    }
    EXPECT_EQ(term > 0.0, variant == 2);
  }
}

}  // namespace
}  // namespace deepig::a3c
