// hec: umbrella module; `import hec;` brings in the whole public library.
export module hec;

export import hec.check;
export import hec.random;
export import hec.quat;
export import hec.pose;
export import hec.dualquat;
export import hec.convention;
export import hec.observation;
export import hec.diagnose;
export import hec.motion;
export import hec.select;
export import hec.daniilidis;
export import hec.ransac;
export import hec.refine;
export import hec.image;
export import hec.metrics;
export import hec.quality;
export import hec.calibrate;
export import hec.stream;
export import hec.guidance;
export import hec.remount;
export import hec.simulate;
export import hec.session;
