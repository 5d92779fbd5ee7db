// One Euro filter (Casiez, Roussel, Vogel, CHI 2012): a low-pass whose cutoff
// rises with the signal's speed, so a fixation is held still (low cutoff)
// and a saccade passes with little lag (high cutoff). Time in seconds from
// the samples themselves, so an irregular frame rate is handled.
#pragma once

#include <cmath>

namespace gazed::algo {

struct OneEuroConfig {
	double min_cutoff_hz = 1.0;    // cutoff at rest: lower is stiller, laggier
	double beta = 0.01;            // cutoff gain per unit/s of speed: higher is faster
	double d_cutoff_hz = 1.0;      // cutoff of the speed estimate
};

class OneEuroFilter {
public:
	void configure(const OneEuroConfig &config)
	{
		config_ = config;
		reset();
	}
	void reset() { primed_ = false; }

	double filter(double x, double t_s)
	{
		if (!primed_ || !(t_s > t_s_)) {
			// First sample, or time did not advance: restart there.
			if (!primed_) {
				x_ = x;
				dx_ = 0.0;
			}
			t_s_ = t_s;
			primed_ = true;
			return x_;
		}
		const double dt = t_s - t_s_;
		t_s_ = t_s;
		const double dx = (x - x_) / dt;
		dx_ += alpha(config_.d_cutoff_hz, dt) * (dx - dx_);
		const double cutoff = config_.min_cutoff_hz + config_.beta * std::fabs(dx_);
		x_ += alpha(cutoff, dt) * (x - x_);
		return x_;
	}

private:
	static double alpha(double cutoff_hz, double dt)
	{
		const double tau = 1.0 / (2.0 * M_PI * cutoff_hz);
		return 1.0 / (1.0 + tau / dt);
	}

	OneEuroConfig config_;
	bool primed_ = false;
	double x_ = 0.0;
	double dx_ = 0.0;
	double t_s_ = 0.0;
};

} // namespace gazed::algo
