// Records ViSP's own numbers for tests/servo/test_vs_visp.py: the IBVS tutorial
// (tutorial/visual-servo/ibvs/tutorial-ibvs-4pts-plotter-gain-adaptive.cpp) run with a
// constant gain, with vpAdaptiveGain(4, 0.4, 30), and with that gain under tight velocity
// limits, plus vpRobot::saturateVelocities on fixed vectors. Built and run by
// bench/servo_visp_record.py; writes one JSON object to argv[1] (default stdout).
#include <cstdio>
#include <string>
#include <vector>

#include <visp3/core/vpConfig.h>
#include <visp3/robot/vpSimulatorCamera.h>
#include <visp3/visual_features/vpFeatureBuilder.h>
#include <visp3/vs/vpAdaptiveGain.h>
#include <visp3/vs/vpServo.h>

static FILE *out = stdout;

static void print_vec(const vpColVector &v)
{
  std::fprintf(out, "[");
  for (unsigned int i = 0; i < v.size(); i++)
    std::fprintf(out, "%s%.17g", i ? ", " : "", v[i]);
  std::fprintf(out, "]");
}

// The tutorial loop, verbatim apart from the gain, the limits and an iteration cap.
static void run(const char *name, bool adaptive, double v_max, double w_max, bool last)
{
  vpHomogeneousMatrix cdMo(0, 0, 0.75, 0, 0, 0);
  vpHomogeneousMatrix cMo(0.15, -0.1, 1., vpMath::rad(10), vpMath::rad(-10), vpMath::rad(50));
  vpPoint point[4];
  point[0].setWorldCoordinates(-0.1, -0.1, 0);
  point[1].setWorldCoordinates(0.1, -0.1, 0);
  point[2].setWorldCoordinates(0.1, 0.1, 0);
  point[3].setWorldCoordinates(-0.1, 0.1, 0);
  vpServo task;
  task.setServo(vpServo::EYEINHAND_CAMERA);
  task.setInteractionMatrixType(vpServo::CURRENT);
  vpAdaptiveGain lambda(4, 0.4, 30);
  if (adaptive)
    task.setLambda(lambda);
  else
    task.setLambda(0.5);
  vpFeaturePoint p[4], pd[4];
  for (unsigned int i = 0; i < 4; i++) {
    point[i].track(cdMo);
    vpFeatureBuilder::create(pd[i], point[i]);
    point[i].track(cMo);
    vpFeatureBuilder::create(p[i], point[i]);
    task.addFeature(p[i], pd[i]);
  }
  vpHomogeneousMatrix wMc, wMo;
  vpSimulatorCamera robot;
  robot.setSamplingTime(0.040);
  if (v_max > 0) {
    robot.setMaxTranslationVelocity(v_max);
    robot.setMaxRotationVelocity(w_max);
  }
  robot.getPosition(wMc);
  wMo = wMc * cMo;
  vpColVector vmax(6);
  for (unsigned int i = 0; i < 3; i++) {
    vmax[i] = robot.getMaxTranslationVelocity();
    vmax[i + 3] = robot.getMaxRotationVelocity();
  }
  std::fprintf(out, "\"%s\": {\"v_max\": %.17g, \"w_max\": %.17g, \"twists\": [", name, vmax[0], vmax[3]);
  unsigned int iter = 0;
  double err = 0;
  while (iter < 2000) {
    robot.getPosition(wMc);
    cMo = wMc.inverse() * wMo;
    for (unsigned int i = 0; i < 4; i++) {
      point[i].track(cMo);
      vpFeatureBuilder::create(p[i], point[i]);
    }
    vpColVector v = task.computeControlLaw();
    robot.setVelocity(vpRobot::CAMERA_FRAME, v);  // integrates saturateVelocities(v, vmax)
    err = (task.getError()).sumSquare();
    if (err < 0.0001)
      break;
    std::fprintf(out, "%s", iter ? ", " : "");
    print_vec(vpRobot::saturateVelocities(v, vmax, false));
    iter++;
  }
  std::fprintf(out, "], \"iterations\": %u, \"final_sum_square\": %.17g}%s\n", iter, err, last ? "" : ",");
}

int main(int argc, char **argv)
{
  if (argc > 1)
    out = std::fopen(argv[1], "w");  // vpSimulatorCamera prints "Excess velocity" to stdout
  std::fprintf(out, "{\"visp_version\": \"%d.%d.%d\",\n", VISP_VERSION_MAJOR, VISP_VERSION_MINOR, VISP_VERSION_PATCH);
  run("constant_0.5", false, -1, -1, false);
  run("adaptive_4_0.4_30", true, -1, -1, false);
  run("adaptive_4_0.4_30_saturated", true, 0.02, 0.1, false);
  // vpRobot::saturateVelocities on fixed vectors (the example in vpRobot.cpp's doc first).
  double cases[3][6] = {{0.1, 0.2, 0.3, vpMath::rad(10), vpMath::rad(-10), vpMath::rad(20)},
                        {-0.5, 0.1, 0.0, 0.0, 0.0, 0.05},
                        {0.01, -0.02, 0.03, 0.1, 0.2, -0.3}};
  vpColVector v_max(6);
  for (unsigned int i = 0; i < 3; i++) {
    v_max[i] = 0.3;
    v_max[i + 3] = vpMath::rad(10);
  }
  std::fprintf(out, "\"saturate_velocities\": {\"v_max\": ");
  print_vec(v_max);
  std::fprintf(out, ", \"cases\": [");
  for (int c = 0; c < 3; c++) {
    vpColVector v(6);
    for (unsigned int i = 0; i < 6; i++)
      v[i] = cases[c][i];
    std::fprintf(out, "%s{\"in\": ", c ? ", " : "");
    print_vec(v);
    std::fprintf(out, ", \"out\": ");
    print_vec(vpRobot::saturateVelocities(v, v_max, false));
    std::fprintf(out, "}");
  }
  std::fprintf(out, "]}}\n");
  std::fclose(out);
  return 0;
}
