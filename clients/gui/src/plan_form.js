// The plan panel's fields read as the API's messages: PlannerOptions (planner.proto) and the
// geographic home of an export. The fields say in the page what they are: an option field is
// `<input data-option="d_max_m">` (`data-deg` when it is typed in degrees and sent in radians,
// `data-int` for a whole number), a selection box corner `<input data-box="min" data-axis="x">`.
// An empty field is left out (the planner's default, shown as the field's placeholder); one that
// is not a number is an error naming the field by its label. Ranges are the server's to check:
// its INVALID_ARGUMENT names the option.

function text(element) {
  return element.textContent.trim().replace(/\s+/g, ' ');
}

/** What the page calls a field: its label's text ("min x"). */
function fieldLabel(input) {
  return input.labels && input.labels[0] ? text(input.labels[0]) : input.id;
}

/** And with its group's legend ("selection box min x"). */
function fieldName(input) {
  const legend = input.closest('fieldset')?.querySelector('legend');
  return legend ? `${text(legend)} ${fieldLabel(input)}` : fieldLabel(input);
}

/** The field's number, or undefined when it is empty; throws naming the field otherwise. */
export function readNumber(input, {integer = false} = {}) {
  const text = input.value.trim();
  if (text === '') return undefined;
  const value = Number(text);
  if (!Number.isFinite(value))
    throw new Error(`${fieldName(input)}: '${input.value}' is not a number`);
  if (integer && !Number.isInteger(value))
    throw new Error(`${fieldName(input)}: '${input.value}' is not a whole number`);
  return value;
}

/** PlannerOptions from the fields inside `panel`. */
export function readPlannerOptions(panel) {
  const options = {};
  for (const input of panel.querySelectorAll('[data-option]')) {
    const value = readNumber(input, {integer: 'int' in input.dataset});
    if (value === undefined) continue;
    options[input.dataset.option] = 'deg' in input.dataset ? (value * Math.PI) / 180 : value;
  }
  const corners = {min: {}, max: {}};
  const given = [];
  const missing = [];
  for (const input of panel.querySelectorAll('[data-box]')) {
    const value = readNumber(input);
    (value === undefined ? missing : given).push(fieldLabel(input));
    corners[input.dataset.box][input.dataset.axis] = value;
  }
  if (given.length > 0 && missing.length > 0)
    throw new Error(`selection box: ${missing.join(', ')} missing (give all six corners ` +
                    'or none for the whole mesh)');
  if (given.length > 0) {
    options.selection_box_min = corners.min;
    options.selection_box_max = corners.max;
  }
  return options;
}

/** ExportRequest's home fields (none: the server's default home); latitude and longitude go
 *  together. */
export function readGeoHome(latitude, longitude, altitude) {
  const lat = readNumber(latitude);
  const lon = readNumber(longitude);
  const alt = readNumber(altitude);
  if ((lat === undefined) !== (lon === undefined))
    throw new Error(`${fieldName(lat === undefined ? latitude : longitude)} missing: ` +
                    'latitude and longitude go together');
  if (lat === undefined) {
    if (alt !== undefined)
      throw new Error(`${fieldName(altitude)} needs the latitude and longitude too`);
    return {};
  }
  return {home_latitude_deg: lat, home_longitude_deg: lon, home_altitude_m: alt || 0};
}
