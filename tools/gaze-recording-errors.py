#!/usr/bin/env python3
"""Where a gaze run on a gazed-make-sequence recording goes wrong, against its truth.

Usage: tools/gaze-recording-errors.py DIR
  DIR holds pointer-gaze.gzrec.truth.jsonl and gaze/results.jsonl, as left by
  `pointer_scenario make DIR SEED` and `pointer_scenario run DIR gaze`.

Prints (docs/POINTER.md, "The gaze pointer's recording"):
- the uncalibrated gaze's angle from the truth (the mean of the two eyes'),
  median and 90th percentile;
- per eye, the kept iris edge pixels (median, and on how many frames the
  gaze tracker's edge term has its 15), and the median distance of the
  observed pupil (limbus fit) and of the gaze's projected pupil from the
  true pupil, px;
- for each of the last six saccades (the test fixations): how far the head
  turns and the measured gaze (camera frame, both eyes, uncalibrated) moves
  from the 2nd to the 30th frame after the saccade's start, while the true
  gaze stays (the pointer's lag during the head ramp), and the eyeball
  midpoint's image position and depth against the truth's at frames 2 and 30,
  and how far each eye's pupil moves in the image over the same frames: the
  truth's, the observed one's (limbus fit) and the gaze's projected one's;
- the fixations without the calibration procedure (whose retries put a
  replay out of step): the least-squares affine map from each fixation's
  mean uncalibrated gaze (from its 12th frame on, frames not held) to its
  true gaze, over all fixations. Its residual is the floor that an affine
  calibration could reach on this recording; its inverse diagonal is the
  gaze's gain (measured degrees per true degree, yaw and pitch); the
  frame-to-frame spread within fixations, mapped through it, is the jitter
  in true degrees before the pointer's filters;
- per eye, the eye-corner landmarks' midpoint against the truth's corners
  (x, px; the corner anchor places the eyeball from it): mean and spread,
  and its least-squares line in the true pupil's place in the eye (x from
  the true corners' midpoint, in eye widths) and the true head yaw (deg from
  its mean): a corner error that follows the eye or the head moves the
  eyeball with it, which the pipeline cannot tell from a gaze or head turn.
Plain Python, no third-party modules.
"""
import json
import math
import statistics
import sys


def angles(v):
    return (math.degrees(math.atan2(v[0], -v[2])),
            math.degrees(math.asin(max(-1.0, min(1.0, v[1])))))


def true_gaze(t):
    """The truth's gaze of both eyes: the normalised sum of the two directions."""
    c = [a + b for a, b in zip(t['right']['gaze'], t['left']['gaze'])]
    n = math.sqrt(sum(v * v for v in c))
    return [v / n for v in c]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    def read_jsonl(path):
        try:
            with open(path) as f:
                return [json.loads(l) for l in f if l.strip()]
        except OSError as e:
            sys.exit('gaze-recording-errors: %s' % e)
        except ValueError as e:
            sys.exit('gaze-recording-errors: %s: not JSON Lines: %s' % (path, e))

    truth = read_jsonl(d + '/pointer-gaze.gzrec.truth.jsonl')
    results = read_jsonl(d + '/gaze/results.jsonl')
    if not truth or not truth[0].get('header'):
        sys.exit('gaze-recording-errors: %s/pointer-gaze.gzrec.truth.jsonl: no header line' % d)
    header, truth = truth[0], truth[1:]
    by_frame = {r['frame']: r for r in results}
    starts = [i for i, t in enumerate(truth) if 'saccade' in t.get('events', [])]

    errors = []
    for r in results:
        if r.get('gaze', {}).get('valid') and not r['gaze'].get('held'):
            g = true_gaze(truth[r['frame']])
            c = sum(a * b for a, b in zip(r['gaze']['dir'], g))
            errors.append(math.degrees(math.acos(max(-1.0, min(1.0, c)))))
    if errors:
        errors.sort()
        print('uncalibrated gaze error (both eyes, frames not held): median %.2f deg, '
              'p90 %.2f (%d frames)' % (statistics.median(errors),
                                        errors[int(0.9 * (len(errors) - 1))], len(errors)))

    for eye in ('right', 'left'):
        edges = [r['eyes'][eye]['iris_edges'] for r in results
                 if 'iris_edges' in r.get('eyes', {}).get(eye, {})]
        if edges:
            print('%s eye: kept iris edges median %d, at least 15 (the edge term) on %d of %d '
                  'frames' % (eye, statistics.median_low(edges), sum(e >= 15 for e in edges),
                              len(edges)))
    for eye in ('right', 'left'):
        obs, proj = [], []
        for r in results:
            e = r.get('eyes', {}).get(eye)
            if not e or 'observed_pupil' not in e or 'pupil' not in e:
                continue
            tp = truth[r['frame']][eye]['pupil_px']
            obs.append(math.dist(e['observed_pupil'], tp))
            proj.append(math.dist(e['pupil'], tp))
        if obs:
            print('%s eye: from the true pupil, median: observed %.2f px, the gaze\'s '
                  'projected pupil %.2f px (%d frames)' % (eye, statistics.median(obs),
                                                          statistics.median(proj), len(obs)))

    def project(p, focal):
        return (header['cx'] + focal * p[0] / p[2], header['cy'] + focal * p[1] / p[2])

    for s in starts[-6:]:
        a, b = by_frame.get(s + 2), by_frame.get(s + 30)
        if s + 30 >= len(truth) or not all(r and r.get('gaze', {}).get('valid') for r in (a, b)):
            print('saccade at frame %d: no gaze at +2 or +30' % s)
            continue
        ta, tb = truth[s + 2], truth[s + 30]
        ma, mb = angles(a['gaze']['dir']), angles(b['gaze']['dir'])
        ga, gb = angles(true_gaze(ta)), angles(true_gaze(tb))
        row = []
        for r, t in ((a, ta), (b, tb)):
            mid = [(p + q) / 2 for p, q in zip(t['right']['eyeball_centre_mm'],
                                               t['left']['eyeball_centre_mm'])]
            pt = project(mid, header['focal_px'])
            o = r['gaze']['origin_mm']
            pm = project(o, r['head']['focal_px'])
            row.append('(%+.1f, %+.1f) px, depth %+.0f mm' % (pm[0] - pt[0], pm[1] - pt[1],
                                                             o[2] - mid[2]))
        print('saccade at frame %d, +2 to +30: head turns (%+.1f, %+.1f) deg, measured gaze '
              'moves (%+.1f, %+.1f), true gaze (%+.1f, %+.1f); eyeball midpoint minus '
              'truth %s at +2, %s at +30' % (
                  s, tb['head']['yaw_deg'] - ta['head']['yaw_deg'],
                  tb['head']['pitch_deg'] - ta['head']['pitch_deg'], mb[0] - ma[0],
                  mb[1] - ma[1], gb[0] - ga[0], gb[1] - ga[1], row[0], row[1]))
        moves = []
        for eye in ('right', 'left'):
            ea, eb = a['eyes'].get(eye, {}), b['eyes'].get(eye, {})
            if not all(k in e for e in (ea, eb) for k in ('observed_pupil', 'pupil')):
                continue
            d = lambda p, q: '(%+.1f, %+.1f)' % (q[0] - p[0], q[1] - p[1])
            moves.append('%s true %s, observed %s, the gaze\'s %s' % (
                eye, d(ta[eye]['pupil_px'], tb[eye]['pupil_px']),
                d(ea['observed_pupil'], eb['observed_pupil']), d(ea['pupil'], eb['pupil'])))
        print('    the pupil moves, px: ' + '; '.join(moves))

    fixations(truth, by_frame, starts)
    corners(truth, results)


def solve3(m, v):
    """Solves the 3x3 system m x = v (Cramer's rule); None when singular."""
    def det(a):
        return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    d = det(m)
    if abs(d) < 1e-12:
        return None
    out = []
    for k in range(3):
        mk = [[v[i] if j == k else m[i][j] for j in range(3)] for i in range(3)]
        out.append(det(mk) / d)
    return out


def fixations(truth, by_frame, starts):
    fixes, held, total = [], 0, 0
    for k, s in enumerate(starts):
        end = starts[k + 1] if k + 1 < len(starts) else len(truth)
        measured, true = [], []
        for i in range(s + 12, end):
            t = truth[i]
            if not t.get('face') or 'right' not in t:
                continue
            total += 1
            r = by_frame.get(t['frame'])
            g = r.get('gaze', {}) if r else {}
            if not g.get('valid') or g.get('held'):
                held += 1
                continue
            measured.append(angles(g['dir']))
            true.append(angles(true_gaze(t)))
        if len(measured) >= 5:
            fixes.append((measured, [statistics.fmean(a[j] for a in true) for j in (0, 1)]))
    if len(fixes) < 4:
        print('fixations: fewer than 4 with a gaze, no map')
        return
    rows = [[statistics.fmean(a[0] for a in m), statistics.fmean(a[1] for a in m), 1.0]
            for m, _ in fixes]
    normal = [[sum(r[i] * r[j] for r in rows) for j in range(3)] for i in range(3)]
    coef = []
    for j in (0, 1):
        c = solve3(normal, [sum(r[i] * f[1][j] for r, f in zip(rows, fixes)) for i in range(3)])
        if c is None:
            print('fixations: the measured gaze does not vary, no map')
            return
        coef.append(c)
    apply = lambda a: [c[0] * a[0] + c[1] * a[1] + c[2] for c in coef]
    residual = [math.dist(apply(r), f[1]) for r, f in zip(rows, fixes)]
    spread = [0.0, 0.0]
    for m, _ in fixes:
        mapped = [apply(a) for a in m]
        for j in (0, 1):
            spread[j] += statistics.pvariance([p[j] for p in mapped])
    print('fixations (%d, without the calibration): affine floor %.2f deg RMS, max %.2f; '
          'gain yaw %.2f pitch %.2f; jitter %.2f / %.2f deg RMS (yaw / pitch, true degrees); '
          'held or no gaze on %d of %d frames' % (
              len(fixes), math.sqrt(statistics.fmean(e * e for e in residual)), max(residual),
              1.0 / coef[0][0] if coef[0][0] else float('inf'),
              1.0 / coef[1][1] if coef[1][1] else float('inf'),
              math.sqrt(spread[0] / len(fixes)), math.sqrt(spread[1] / len(fixes)), held, total))


def corners(truth, results):
    # The 68-point layout's outer and inner corners of each eye.
    index = {'right': (36, 39), 'left': (42, 45)}
    for eye, (a, b) in index.items():
        rows = []
        for r in results:
            lm = r.get('landmarks')
            if not r.get('face') or not lm or r['frame'] >= len(truth):
                continue
            t = truth[r['frame']]
            e = t.get(eye, {})
            if not t.get('face') or 'lids_px' not in e or e.get('closed') or not e.get('pupil_visible'):
                continue
            lids = e['lids_px']
            mid = (lids[0][0] + lids[3][0]) / 2
            width = abs(lids[3][0] - lids[0][0])
            if width < 1.0:
                continue
            rows.append(((lm[a][0] + lm[b][0]) / 2 - mid, (e['pupil_px'][0] - mid) / width,
                         t['head']['yaw_deg']))
        if len(rows) < 10:
            print('%s eye corners: fewer than 10 frames with open eyes' % eye)
            continue
        yaw0 = statistics.fmean(r[2] for r in rows)
        # A still head's yaw does not vary: its column is left out (0).
        yaw_varies = max(r[2] for r in rows) - min(r[2] for r in rows) > 0.5
        x = [(1.0, r[1], r[2] - yaw0 if yaw_varies else 0.0) for r in rows]
        normal = [[sum(v[i] * v[j] for v in x) for j in range(3)] for i in range(3)]
        if not yaw_varies:
            normal[2][2] = 1.0
        c = solve3(normal, [sum(v[i] * r[0] for v, r in zip(x, rows)) for i in range(3)])
        if c is None:
            # Nothing varies but the error (the eyes still too): its mean.
            c = [statistics.fmean(r[0] for r in rows), 0.0, 0.0]
        resid = [r[0] - (c[0] + c[1] * v[1] + c[2] * v[2]) for v, r in zip(x, rows)]
        print('%s eye corners: x error %+.2f px mean, %.2f sd (%d frames); per eye width of the '
              'pupil\'s place %+.2f px, per deg of head yaw %+.3f px, %.2f sd left (the pupil '
              'spans %.2f eye widths, the yaw %.1f deg)' % (
                  eye, statistics.fmean(r[0] for r in rows), statistics.pstdev(r[0] for r in rows),
                  len(rows), c[1], c[2], statistics.pstdev(resid),
                  max(r[1] for r in rows) - min(r[1] for r in rows),
                  max(r[2] for r in rows) - min(r[2] for r in rows)))


if __name__ == '__main__':
    main()
